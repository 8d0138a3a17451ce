//! Joining the results files of a sweep's shards into the results.csv an unsharded sweep writes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::error::SweepError;
use super::plan::parse_id;
use super::results::{io, read_csv, read_manifest, shard_of_name, write_atomic, write_csv};

/// Joins the shard results found in `dirs` (every `results.shard-I-of-N.csv` there; the same sweep,
/// all N parts once each) into `out/results.csv`, rows in run order: the file an unsharded sweep
/// writes. Also writes `out/sweep.json`. The runs' directories stay where the shards wrote them.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<PathBuf, SweepError> {
    let mut manifest: Option<serde_json::Value> = None;
    let mut parts: BTreeMap<usize, PathBuf> = BTreeMap::new();
    let mut count: Option<usize> = None;
    for dir in dirs {
        let m = read_manifest(dir)?;
        if let Some(first) = &manifest {
            if first.get("fingerprint") != m.get("fingerprint") {
                return Err(SweepError::Mismatch {
                    path: dir.clone(),
                    message: "holds a different sweep than the directories before it".into(),
                });
            }
        }
        manifest.get_or_insert(m);
        let entries = std::fs::read_dir(dir).map_err(io("cannot list", dir))?;
        for e in entries {
            let e = e.map_err(io("cannot list", dir))?;
            let Some((i, n)) = shard_of_name(&e.file_name().to_string_lossy()) else {
                continue;
            };
            if *count.get_or_insert(n) != n {
                return Err(SweepError::Mismatch {
                    path: e.path(),
                    message: format!("is one of {n} parts, others are of {}", count.unwrap_or(0)),
                });
            }
            let path = e.path();
            let canon = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
            if let Some(prev) = parts.get(&i) {
                if canon(prev) != canon(&path) {
                    return Err(SweepError::Mismatch {
                        path,
                        message: format!("part {i} is also in {}", prev.display()),
                    });
                }
            }
            parts.insert(i, path);
        }
    }
    let manifest = manifest.ok_or_else(|| SweepError::Shard("no directories to merge".into()))?;
    let n = count.ok_or_else(|| SweepError::Mismatch {
        path: dirs[0].clone(),
        message: "no results.shard-I-of-N.csv files".into(),
    })?;
    if let Some(missing) = (0..n).find(|i| !parts.contains_key(i)) {
        return Err(SweepError::Mismatch {
            path: dirs[0].clone(),
            message: format!(
                "part {missing} of {n} (results.shard-{missing}-of-{n}.csv) is missing"
            ),
        });
    }
    let expected = manifest.get("runs").and_then(|r| r.as_u64()).unwrap_or(0) as usize;
    let ids = id_format(&manifest);
    let mut header: Option<Vec<String>> = None;
    let mut rows: Vec<Vec<String>> = Vec::new();
    for (&i, path) in &parts {
        let (h, r) = read_csv(path)?;
        // Compared with the sweep's columns (sweep.json), not with another part, so that the
        // part at fault is the one named.
        let columns: Option<Vec<String>> = manifest
            .get("columns")
            .and_then(|c| serde_json::from_value(c.clone()).ok());
        let reference = columns.as_ref().or(header.as_ref());
        if h.first().map(String::as_str) != Some("run") || reference.is_some_and(|c| *c != h) {
            return Err(SweepError::Mismatch {
                path: path.clone(),
                message: if h.is_empty() {
                    "is empty, not a results file".into()
                } else {
                    "has other columns than the sweep's (sweep.json)".into()
                },
            });
        }
        header.get_or_insert(h);
        check_part(path, &r, i, n, expected, ids)?;
        rows.extend(r);
    }
    rows.sort_by(|a, b| a.first().cmp(&b.first()));
    if let Some(w) = rows.windows(2).find(|w| w[0].first() == w[1].first()) {
        return Err(SweepError::Mismatch {
            path: out.to_path_buf(),
            message: format!(
                "run {} is in two parts",
                w[0].first().map_or("", |s| s.as_str())
            ),
        });
    }
    if rows.len() != expected {
        return Err(SweepError::Mismatch {
            path: out.to_path_buf(),
            message: format!(
                "the parts hold {} runs, the sweep has {expected}",
                rows.len()
            ),
        });
    }
    std::fs::create_dir_all(out).map_err(io("cannot create", out))?;
    let mpath = out.join("sweep.json");
    match std::fs::read_to_string(&mpath) {
        Ok(_) => {
            if read_manifest(out)?.get("fingerprint") != manifest.get("fingerprint") {
                return Err(SweepError::Mismatch {
                    path: out.to_path_buf(),
                    message: "holds a different sweep".into(),
                });
            }
        }
        Err(_) => write_atomic(
            &mpath,
            serde_json::to_string_pretty(&manifest)
                .unwrap_or_default()
                .as_bytes(),
        )?,
    }
    let path = out.join("results.csv");
    let refs: Vec<&[String]> = rows.iter().map(Vec::as_slice).collect();
    write_csv(&path, &header.unwrap_or_default(), &refs)?;
    Ok(path)
}

/// (grid points, samples, sampled) of a manifest, None for one written before they were kept.
fn id_format(manifest: &serde_json::Value) -> Option<(usize, usize, bool)> {
    let num = |k: &str| manifest.get(k)?.as_u64().map(|n| n as usize);
    Some((
        num("grid_points")?,
        num("samples")?,
        manifest.get("sampled")?.as_bool()?,
    ))
}

/// Part `i` of `n` holds exactly its own runs (the indices that are `i` modulo `n`), each a run
/// id of the sweep: a row whose id was changed, or a part with rows missing, is blamed on
/// that part's file.
fn check_part(
    path: &Path,
    rows: &[Vec<String>],
    i: usize,
    n: usize,
    runs: usize,
    ids: Option<(usize, usize, bool)>,
) -> Result<(), SweepError> {
    let bad = |message: String| SweepError::Mismatch {
        path: path.to_path_buf(),
        message,
    };
    let want = if i < runs { (runs - i).div_ceil(n) } else { 0 };
    if rows.len() != want {
        return Err(bad(format!(
            "part {i} of {n} holds {} rows, its runs are {want}",
            rows.len()
        )));
    }
    let Some((points, samples, sampled)) = ids else {
        return Ok(());
    };
    for r in rows {
        let id = r.first().map_or("", String::as_str);
        match parse_id(id, points, samples, sampled) {
            Some(k) if k % n == i => {}
            Some(k) => {
                return Err(bad(format!(
                    "row `{id}` is run {k}, which belongs to part {} of {n}, not to part {i}",
                    k % n
                )))
            }
            None => return Err(bad(format!("row `{id}` is no run id of this sweep"))),
        }
    }
    Ok(())
}
