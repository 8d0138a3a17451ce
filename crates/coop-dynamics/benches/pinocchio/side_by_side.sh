#!/usr/bin/env bash
# N alternating rounds of `coop bench dynamics` and the Pinocchio 4.1 C++ harness
# (shared/anchors/pinocchio-bench, built as its README says: bench_native and bench_lib, with
# models/<robot>.txt saved by bench_lib --save-model) on core 1, panda and ur5.
# Usage, from the repository root after `cargo build --release -p coop-cli`:
#   PINBENCH=/path/to/built/pinocchio-bench PYTHON=/path/to/venv/bin/python N=5 \
#     crates/coop-dynamics/benches/pinocchio/side_by_side.sh > results.txt
#   python3 crates/coop-dynamics/benches/pinocchio/table.py results.txt
set -u
PINBENCH=${PINBENCH:?set PINBENCH to the folder with bench_native, bench_lib and models/}
PYTHON=${PYTHON:?set PYTHON to the venv python that has pin and example-robot-data}
N=${N:-5}
COOP=${COOP:-$PWD/target/release/coop}   # run from the repository root
R=$($PYTHON -m cmeel cmake)/share/example-robot-data/robots
ALGOS=rnea,crba_sym,coriolis,gravity,aba,frame_jacobian
echo "START $(date -u +%FT%TZ) load $(cat /proc/loadavg)"
for round in $(seq 1 $N); do
  for robot in panda ur5; do
    if [ $robot = panda ]; then U=panda.urdf; B=panda_link0; T=panda_hand; PU="$R/panda_description/urdf/panda.urdf";
    else U=ur5.urdf; B=base_link; T=tool0; PU="$R/ur_description/urdf/ur5_robot.urdf"; fi
    (taskset -c 1 $COOP bench dynamics --urdf robots/$U --base $B --tip $T --iters 100000 --reps 7) \
      | awk -v r=$round -v rb=$robot 'NR>2 {print "COOP," r "," rb "," $1 "," $2 "," $3 "," $4}'
    (cd $PINBENCH && taskset -c 1 ./bench_native --model models/$robot.txt --name $robot --base $B --tip $T --iters 100000 --reps 7 --only $ALGOS) | grep RESULT | sed "s/^/R$round,/"
    (cd $PINBENCH && taskset -c 1 ./bench_lib "$PU" --name $robot --base $B --tip $T --iters 100000 --reps 7 --only $ALGOS) | grep RESULT | sed "s/^/R$round,/"
  done
done
echo "END $(date -u +%FT%TZ) load $(cat /proc/loadavg)"
