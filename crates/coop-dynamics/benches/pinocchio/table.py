# Tables from the output of side_by_side.sh (see there).
import sys, statistics as st, collections
rows = open(sys.argv[1]).read().splitlines()
coop = collections.defaultdict(lambda: collections.defaultdict(list))   # robot -> algo -> [(median, min, cpu)]
pin = collections.defaultdict(lambda: collections.defaultdict(list))    # (variant, robot) -> algo -> [(median,min,cpu)]
for l in rows:
    f = l.split(',')
    if f[0] == 'COOP':
        coop[f[2]][f[3]].append((float(f[4]), float(f[5]), float(f[6])))
    elif f[0].startswith('R') and len(f) > 2 and f[1] == 'RESULT':
        variant, robot, algo = f[2], f[3], f[4]
        pin[(variant, robot)][algo].append((float(f[5]), float(f[6]), float(f[11])))
pairs = [('rnea','rnea'), ('crba','crba_sym'), ('coriolis_matrix','coriolis'), ('gravity','gravity'), ('aba','aba'), ('fk_jacobian','frame_jacobian')]
for robot in ['panda', 'ur5']:
    print(f"\n#### {robot}: median over rounds of the per-round wall-clock median (ns per call); in brackets the lowest batch of all rounds; cpu = median over rounds of the thread-CPU median\n")
    print("| coop algorithm | coop | coop cpu | Pinocchio algorithm | native | native cpu | lib | lib cpu | coop / best Pinocchio (median) | (lowest) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for ca, pa in pairs:
        c = coop[robot][ca]; n = pin[('native', robot)][pa]; b = pin[('lib', robot)][pa]
        cm, cmin, ccpu = st.median(x[0] for x in c), min(x[1] for x in c), st.median(x[2] for x in c)
        nm, nmin, ncpu = st.median(x[0] for x in n), min(x[1] for x in n), st.median(x[2] for x in n)
        bm, bmin, bcpu = st.median(x[0] for x in b), min(x[1] for x in b), st.median(x[2] for x in b)
        best, bestmin = min(nm, bm), min(nmin, bmin)
        print(f"| {ca} | {cm:.0f} [{cmin:.0f}] | {ccpu:.0f} | {pa} | {nm:.0f} [{nmin:.0f}] | {ncpu:.0f} | {bm:.0f} [{bmin:.0f}] | {bcpu:.0f} | {cm/best:.2f} | {cmin/bestmin:.2f} |")
    print(f"\nrounds: {len(coop[robot]['rnea'])}")
