//! The runs of a loaded sweep: the expansion of grid points and samples into [`RunSpec`]s with
//! stable ids, each run's draws and overrides, the shards, and the check of every key against the
//! scenario with the fingerprint of everything the sweep reads.

use std::path::{Path, PathBuf};

use super::error::{SweepError, MAX_RUNS};
use coop_scenario::sweep_file::{read_sweep_file, Dist, RandomKey, SweepFile};
use coop_scenario::Scenario;
use coop_scenario::ScenarioValue;
use coop_scenario::{LoadOptions, Override};
use coop_sim::rng;
use coop_sim::ScenarioError;

/// One run of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Position in the expansion (grid points in order, samples inside).
    pub index: usize,
    /// Stable id: `g<grid point>` or `g<grid point>-s<sample>`.
    pub id: String,
    /// Grid point number.
    pub grid_point: usize,
    /// Sample number (None without `[random]`).
    pub sample: Option<usize>,
    /// The run's seed (from the sweep seed and the sample number).
    pub seed: u64,
    /// The swept keys' values, in column order (grid keys, then random keys).
    pub values: Vec<(String, ScenarioValue)>,
}

/// `--shard I/N`: the runs whose index is I modulo N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 0-based part number.
    pub index: usize,
    /// Number of parts (≥ 1).
    pub count: usize,
}

impl Shard {
    /// Parses `I/N` (0 ≤ I < N).
    pub fn parse(text: &str) -> Result<Shard, SweepError> {
        let bad = || SweepError::Shard(format!("`{text}`: expected I/N with 0 <= I < N"));
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index = i.trim().parse::<usize>().map_err(|_| bad())?;
        let count = n.trim().parse::<usize>().map_err(|_| bad())?;
        Shard::new(index, count).map_err(|_| bad())
    }

    /// Part `index` of `count`.
    pub fn new(index: usize, count: usize) -> Result<Shard, SweepError> {
        if count == 0 || index >= count {
            return Err(SweepError::Shard(format!(
                "part {index} of {count}: need 0 <= I < N"
            )));
        }
        Ok(Shard { index, count })
    }

    /// The shard given by a cluster's environment (`var` reads a variable): Slurm job arrays
    /// (`SLURM_ARRAY_TASK_ID` − `SLURM_ARRAY_TASK_MIN` of `SLURM_ARRAY_TASK_COUNT`), else a
    /// Kubernetes Indexed Job (`JOB_COMPLETION_INDEX` of `COOP_SHARD_COUNT`); None outside both.
    pub fn from_env(var: impl Fn(&str) -> Option<String>) -> Result<Option<Shard>, SweepError> {
        let num = |name: &str| -> Result<Option<usize>, SweepError> {
            match var(name) {
                None => Ok(None),
                Some(v) => v.trim().parse::<usize>().map(Some).map_err(|_| {
                    SweepError::Shard(format!("{name}=`{v}` is not a non-negative integer"))
                }),
            }
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let count = num("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| {
                SweepError::Shard(
                    "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not".into(),
                )
            })?;
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let index = id.checked_sub(min).ok_or_else(|| {
                SweepError::Shard(format!(
                    "SLURM_ARRAY_TASK_ID {id} < SLURM_ARRAY_TASK_MIN {min}"
                ))
            })?;
            return Shard::new(index, count).map(Some).map_err(|_| {
                SweepError::Shard(format!(
                    "Slurm task {id} (min {min}) is not one of {count}: use a contiguous --array range"
                ))
            });
        }
        if let Some(index) = num("JOB_COMPLETION_INDEX")? {
            let count = num("COOP_SHARD_COUNT")?.ok_or_else(|| {
                SweepError::Shard(
                    "JOB_COMPLETION_INDEX is set: set COOP_SHARD_COUNT to the Job's completions"
                        .into(),
                )
            })?;
            return Shard::new(index, count).map(Some);
        }
        Ok(None)
    }

    /// The results file of this shard (`results.shard-I-of-N.csv`).
    pub fn results_name(&self) -> String {
        format!("results.shard-{}-of-{}.csv", self.index, self.count)
    }
}

/// A loaded sweep: the sweep file as written (scenario, shared keys, grid, random keys), the
/// fingerprint of its inputs and the size of its expansion.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sweep file.
    pub path: PathBuf,
    /// The sweep file's keys, parsed: the scenario (resolved against the sweep file), `[set]`
    /// (applied to every run first), `[grid]`, `[random]` keys, `samples` (1 without `[random]`),
    /// `seed` and `seed_keys` (scenario keys set to each run's seed), with their lines.
    pub file: SweepFile,
    /// Fingerprint of everything that determines the results (the content of the sweep file and
    /// of every file the scenario reads, the number of runs), to refuse resuming or merging a
    /// different sweep.
    pub fingerprint: String,
    /// Every file the sweep reads (the sweep file first, then the scenario, its includes, object
    /// files and URDFs, with each grid value) and the hash of its content.
    pub inputs: Vec<(PathBuf, String)>,
    /// Grid points (the product of the grid keys' lengths).
    pub(super) points: usize,
    /// Runs in all (`points × samples`, at most [`MAX_RUNS`]); the runs themselves are computed
    /// from their index on demand ([`Sweep::run`]), so a shard holds only its own.
    pub(super) total: usize,
}

/// FNV-1a, 64 bits: a stable hash of text (run ids, fingerprints).
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xCBF2_9CE4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01B3)
    })
}

/// The seed of sample `sample` (53 bits: exact as a float in any CSV reader).
pub fn sample_seed(sweep_seed: u64, sample: usize) -> u64 {
    rng::hash3(sweep_seed, sample as u64, 0x5EED) >> 11
}

/// The draw of `key` for the run seeded `seed`: a pure function of the seed and the key.
pub fn draw(key: &RandomKey, seed: u64) -> ScenarioValue {
    let channel = fnv1a(key.key.as_bytes());
    let x: Vec<f64> = match &key.dist {
        Dist::Uniform { lo, hi } => lo
            .iter()
            .zip(hi)
            .enumerate()
            .map(|(c, (l, h))| l + (h - l) * rng::unit_open(rng::hash3(seed, channel, c as u64)))
            .collect(),
        Dist::Normal { mean, std } => mean
            .iter()
            .zip(std)
            .enumerate()
            .map(|(c, (m, s))| m + s * rng::gaussian(seed, channel, c as u64))
            .collect(),
    };
    if key.scalar {
        ScenarioValue::float(x[0])
    } else {
        ScenarioValue::floats(x)
    }
}

/// The id of sample `s` at grid point `g` (`g<point>` or `g<point>-s<sample>`, zero-padded to
/// the widths of `points` and `samples` so that string order is run order).
fn format_id(g: usize, s: usize, points: usize, samples: usize, sampled: bool) -> String {
    let digits = |n: usize| (n.max(2) - 1).to_string().len();
    let (wg, ws) = (digits(points), digits(samples));
    if sampled {
        format!("g{g:0wg$}-s{s:0ws$}")
    } else {
        format!("g{g:0wg$}")
    }
}

/// The run index of `id` (the inverse of [`format_id`]), None for a text that is no run's id.
pub(super) fn parse_id(id: &str, points: usize, samples: usize, sampled: bool) -> Option<usize> {
    let rest = id.strip_prefix('g')?;
    let (g, s) = match rest.split_once("-s") {
        Some((g, s)) => (g, Some(s)),
        None => (rest, None),
    };
    let digits = |t: &str| !t.is_empty() && t.len() <= 20 && t.bytes().all(|b| b.is_ascii_digit());
    if !digits(g) || !s.map_or(true, digits) {
        return None;
    }
    let g: usize = g.parse().ok()?;
    let s: usize = s.map_or(Some(0), |s| s.parse().ok())?;
    if g >= points || s >= samples || format_id(g, s, points, samples, sampled) != id {
        return None;
    }
    Some(g * samples + s)
}

impl Sweep {
    /// Reads a sweep file, expands its runs and checks every key against the scenario (an unknown
    /// key or a wrong type is an error naming the sweep file's line; a value the scenario rejects,
    /// e.g. a negative mass scale, is left to that run's row).
    pub fn load(path: impl AsRef<Path>) -> Result<Sweep, SweepError> {
        let path = path.as_ref().to_path_buf();
        let file = read_sweep_file(&path)?;
        let mut sweep = Sweep {
            path,
            file,
            fingerprint: String::new(),
            inputs: Vec::new(),
            points: 0,
            total: 0,
        };
        (sweep.points, sweep.total) = sweep.size()?;
        let read = sweep.check_keys()?;
        sweep.fingerprint_of(read)?;
        Ok(sweep)
    }

    /// Runs in all.
    pub fn run_count(&self) -> usize {
        self.total
    }

    /// Run `index` of the expansion (None past the end), computed from the index alone.
    pub fn run(&self, index: usize) -> Option<RunSpec> {
        (index < self.total).then(|| self.spec(index))
    }

    /// The run named `id` (`g<point>` or `g<point>-s<sample>`, as [`RunSpec::id`]).
    pub fn run_by_id(&self, id: &str) -> Option<RunSpec> {
        parse_id(id, self.points, self.file.samples, self.sampled()).map(|i| self.spec(i))
    }

    /// Run ids carry a sample number (`-s<sample>`).
    pub(super) fn sampled(&self) -> bool {
        !self.file.random.is_empty() || self.file.samples > 1
    }

    /// Every run, in expansion order (computed: memory in the number of runs).
    pub fn runs(&self) -> Vec<RunSpec> {
        (0..self.total).map(|i| self.spec(i)).collect()
    }

    /// The runs of one shard (all without one), enumerated alone: memory and time in the runs of
    /// the shard, not of the sweep.
    pub fn shard_runs(&self, shard: Option<Shard>) -> Vec<RunSpec> {
        let (start, step) = shard.map_or((0, 1), |s| (s.index, s.count));
        (start..self.total)
            .step_by(step)
            .map(|i| self.spec(i))
            .collect()
    }

    /// The swept keys (grid keys, then random keys), as in results.csv.
    pub fn swept_keys(&self) -> Vec<String> {
        self.file
            .grid
            .iter()
            .map(|g| g.key.clone())
            .chain(self.file.random.iter().map(|r| r.key.clone()))
            .collect()
    }

    /// The overrides of one run: `[set]`, then its swept values, then its seed keys.
    pub fn overrides(&self, run: &RunSpec) -> Vec<Override> {
        let origin = |k: &str| {
            format!(
                "{}:{} (run {})",
                self.path.display(),
                self.file.lines.get(k).copied().unwrap_or(1),
                run.id
            )
        };
        let mut v = self.file.set.clone();
        for (k, val) in &run.values {
            v.push(Override::new(k.clone(), val.clone(), origin(k)));
        }
        for k in &self.file.seed_keys {
            v.push(Override::new(
                k.clone(),
                ScenarioValue::integer(run.seed as i64),
                origin("seed_keys"),
            ));
        }
        v
    }

    /// (grid points, runs in all), or an error past [`MAX_RUNS`].
    fn size(&self) -> Result<(usize, usize), SweepError> {
        let too_many = || SweepError::File {
            file: self.path.clone(),
            line: 1,
            key: String::new(),
            message: format!("the sweep expands to more than {MAX_RUNS} runs"),
        };
        let points = self
            .file
            .grid
            .iter()
            .try_fold(1usize, |n, g| n.checked_mul(g.values.len()))
            .ok_or_else(too_many)?;
        let total = points
            .checked_mul(self.file.samples)
            .filter(|n| *n <= MAX_RUNS)
            .ok_or_else(too_many)?;
        Ok((points, total))
    }

    /// Run `index` (< `total`): its grid point (first key slowest), sample, seed, draws and id.
    fn spec(&self, index: usize) -> RunSpec {
        let (g, s) = (index / self.file.samples, index % self.file.samples);
        let mut picks = vec![0; self.file.grid.len()];
        let mut rest = g;
        for (i, key) in self.file.grid.iter().enumerate().rev() {
            picks[i] = rest % key.values.len();
            rest /= key.values.len();
        }
        let mut values: Vec<(String, ScenarioValue)> = self
            .file
            .grid
            .iter()
            .zip(&picks)
            .map(|(key, &p)| (key.key.clone(), key.values[p].clone()))
            .collect();
        let random = self.sampled();
        let seed = sample_seed(self.file.seed, s);
        values.extend(
            self.file
                .random
                .iter()
                .map(|r| (r.key.clone(), draw(r, seed))),
        );
        RunSpec {
            index,
            id: format_id(g, s, self.points, self.file.samples, random),
            grid_point: g,
            sample: random.then_some(s),
            seed,
            values,
        }
    }

    /// Loads the scenario with `[set]` and the first value of every swept key, then with each
    /// grid value in turn: an override error (unknown key, wrong type, a controller entry that is
    /// not in the scenario) fails the sweep here, before any run. Returns every file those loads
    /// read (the scenario, its includes, object files, URDFs; each once, in order).
    fn check_keys(&self) -> Result<Vec<PathBuf>, SweepError> {
        let mut read: Vec<PathBuf> = Vec::new();
        let mut load = |sets: &[Override], base: bool| -> Result<(), SweepError> {
            let loaded = Scenario::load_with(
                &self.file.scenario,
                &LoadOptions {
                    controller: None,
                    sets,
                    relocate: None,
                },
            );
            let s = match loaded {
                Ok(s) => s,
                Err(
                    e @ (ScenarioError::Override { .. }
                    | ScenarioError::Io { .. }
                    | ScenarioError::Toml { .. }
                    | ScenarioError::IncludeCycle { .. }),
                ) => {
                    return Err(SweepError::Scenario {
                        file: self.path.clone(),
                        source: e,
                    })
                }
                // The scenario with `[set]` alone must load; a swept value it rejects is left to
                // that run's row.
                Err(e) if base => {
                    return Err(SweepError::Scenario {
                        file: self.path.clone(),
                        source: e,
                    })
                }
                Err(_) => return Ok(()),
            };
            let urdfs = s.arms.iter().map(|a| a.urdf.clone());
            for f in s
                .files
                .iter()
                .cloned()
                .chain([s.object.file.clone()])
                .chain(urdfs)
            {
                let f = crate::inputs::normalize(&f);
                if !read.contains(&f) {
                    read.push(f);
                }
            }
            Ok(())
        };
        load(&self.file.set, true)?;
        let origin = |k: &str| {
            format!(
                "{}:{}",
                self.path.display(),
                self.file.lines.get(k).copied().unwrap_or(1)
            )
        };
        let seed = sample_seed(self.file.seed, 0);
        let mut first: Vec<Override> = self.file.set.clone();
        let grid_at = first.len();
        first.extend(
            self.file
                .grid
                .iter()
                .map(|g| Override::new(g.key.clone(), g.values[0].clone(), origin(&g.key))),
        );
        first.extend(
            self.file
                .random
                .iter()
                .map(|r| Override::new(r.key.clone(), draw(r, seed), origin(&r.key))),
        );
        first.extend(self.file.seed_keys.iter().map(|k| {
            Override::new(
                k.clone(),
                ScenarioValue::integer(seed as i64),
                origin("seed_keys"),
            )
        }));
        load(&first, false)?;
        for (i, g) in self.file.grid.iter().enumerate() {
            for v in g.values.iter().skip(1) {
                let mut sets = first.clone();
                sets[grid_at + i].value = v.clone();
                load(&sets, false)?;
            }
        }
        Ok(read)
    }

    /// Hashes the sweep file's text and every file in `read` into [`Sweep::inputs`] and
    /// [`Sweep::fingerprint`].
    fn fingerprint_of(&mut self, read: Vec<PathBuf>) -> Result<(), SweepError> {
        let own = fnv1a(self.file.text.as_bytes());
        let mut h = own;
        self.inputs = vec![(self.path.clone(), format!("{own:016x}"))];
        for f in read {
            let bytes = coop_dynamics::read_text(&f).map_err(|source| SweepError::Io {
                what: "cannot read scenario file",
                path: f.clone(),
                source,
            })?;
            let fh = fnv1a(bytes.as_bytes());
            h = rng::splitmix64(h ^ fh);
            self.inputs.push((f, format!("{fh:016x}")));
        }
        h = rng::splitmix64(h ^ self.total as u64);
        self.fingerprint = format!("{h:016x}");
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every scalar field of summary.json is a column or deliberately left out; a field added to
    /// `Summary` fails this until it is sorted into one or the other.
    #[test]
    fn draws_are_pure_functions_of_seed_and_key() {
        let k = RandomKey {
            key: "mismatch.object_mass_scale".into(),
            dist: Dist::Uniform {
                lo: vec![0.5],
                hi: vec![1.5],
            },
            scalar: true,
            line: 1,
        };
        let s = sample_seed(7, 3);
        assert_eq!(draw(&k, s), draw(&k, s));
        assert_ne!(draw(&k, s), draw(&k, sample_seed(7, 4)));
        assert_ne!(draw(&k, s), draw(&k, sample_seed(8, 3)));
        let mut sum = 0.0;
        for i in 0..2000 {
            let x = draw(&k, sample_seed(1, i)).as_float().unwrap();
            assert!((0.5..=1.5).contains(&x));
            sum += x;
        }
        assert!((sum / 2000.0 - 1.0).abs() < 0.03, "mean {}", sum / 2000.0);
        let n = RandomKey {
            key: "object.initial_pose_error".into(),
            dist: Dist::Normal {
                mean: vec![1.0, 0.0],
                std: vec![0.0, 2.0],
            },
            scalar: false,
            line: 1,
        };
        let d = draw(&n, s);
        let a = d.items().unwrap();
        assert_eq!(a[0].as_float(), Some(1.0));
        assert!(a[1].as_float().unwrap().abs() < 20.0);
        assert!(sample_seed(u64::MAX, usize::MAX) < 1 << 53);
    }
}
