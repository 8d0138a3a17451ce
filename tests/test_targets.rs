//! Every package's integration tests are one binary, `tests/integration.rs`, whose modules are the
//! other files of `tests/` (README, Development); files whose binary installs a global allocator
//! are `[[test]]` targets of their own. With `autotests = false`, cargo would silently skip a new
//! file under `tests/` that is neither: this test fails instead, naming it.
use std::path::Path;

/// The `mod name;` declarations of a test crate root.
fn modules(root: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(root).unwrap_or_default();
    text.lines()
        .filter_map(|l| l.trim().strip_prefix("mod ")?.strip_suffix(';'))
        .map(str::to_string)
        .collect()
}

/// The `path = "tests/…"` entries of a manifest's `[[test]]` targets.
fn test_targets(manifest: &str) -> Vec<String> {
    manifest
        .lines()
        .filter_map(|l| l.trim().strip_prefix("path = \"tests/")?.strip_suffix('"'))
        .map(str::to_string)
        .collect()
}

#[test]
fn every_file_under_tests_is_compiled() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut packages = vec![repo.to_path_buf()];
    for e in std::fs::read_dir(repo.join("crates")).unwrap() {
        packages.push(e.unwrap().path());
    }
    let mut checked = 0;
    for pkg in packages {
        let tests = pkg.join("tests");
        let Ok(entries) = std::fs::read_dir(&tests) else {
            continue;
        };
        let manifest = std::fs::read_to_string(pkg.join("Cargo.toml")).unwrap();
        let files: Vec<String> = entries
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".rs"))
            .collect();
        if files.is_empty() {
            continue;
        }
        assert!(
            manifest.contains("\nautotests = false\n"),
            "{}: tests/ has Rust files but the manifest keeps autotests",
            pkg.display()
        );
        let targets = test_targets(&manifest);
        assert!(
            targets.iter().any(|t| t == "integration.rs"),
            "{}",
            pkg.display()
        );
        let mods = modules(&tests.join("integration.rs"));
        for f in &files {
            let stem = f.trim_end_matches(".rs");
            assert!(
                targets.contains(f) || mods.iter().any(|m| m == stem),
                "{}: neither a `mod {stem};` of tests/integration.rs nor a [[test]] target",
                tests.join(f).display()
            );
            checked += 1;
        }
        for m in &mods {
            assert!(
                tests.join(format!("{m}.rs")).exists() || tests.join(m).join("mod.rs").exists(),
                "{}: `mod {m};` names no file",
                tests.join("integration.rs").display()
            );
        }
    }
    assert!(checked > 50, "only {checked} test files found");
}
