//! The experiment programs: a tiny Table I config runs end to end and its artifacts are reused.

use std::process::Command;

#[test]
fn a_tiny_table1_config_runs_end_to_end_and_reuses_its_cache() {
    let dir = std::env::temp_dir().join(format!("ngdf-table1-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let config = format!(
        "seed = 1\nout = \"{out}\"\ncache = \"{cache}\"\nfamilies = [\"mug\"]\nobject_seeds = [0, 1]\ntrain_seeds = [1, 2]\ncandidates = 120\n\
         queries = 3000\nviews = 1\nnear_fraction = 0.5\nepochs = 1\nepoch_samples = 1000\nbatch = 64\nlr = 1e-3\nlr_final_fraction = 0.1\nlayers = 2\nhidden = 32\n\
         eval_queries = 2\nlevelset_steps = 20\n",
        out = dir.join("out").display(),
        cache = dir.join("cache").display()
    );
    let path = dir.join("tiny.toml");
    std::fs::write(&path, config).unwrap();
    let run = || Command::new(env!("CARGO_BIN_EXE_table1")).arg(&path).output().unwrap();
    let first = run();
    let stdout = String::from_utf8_lossy(&first.stdout);
    assert!(first.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&first.stderr));
    let md = std::fs::read_to_string(dir.join("out/table1.md")).unwrap();
    // Each family's row pools 2 objects x 2 training seeds of 2 queries; every run has its row.
    assert!(md.contains("| mug | filtered | 4 | 8 |") && md.contains("| mug | unfiltered | 4 | 8 |"), "{md}");
    for run in ["| mug_0 | 1 | filtered | 2 |", "| mug_1 | 2 | unfiltered | 2 |"] {
        assert!(md.contains(run), "{run}: {md}");
    }
    assert!(md.contains("| 0.86 |") && md.contains("| 0.68 |"), "the paper's numbers are beside ours: {md}");
    assert!(md.contains("filtered minus unfiltered") && md.contains("| mug | "), "the filter's effect: {md}");
    let df = ngdf::io::read_parquet(dir.join("out/results.parquet")).unwrap();
    assert_eq!(df.height(), 8);
    for f in ["results.csv", "table1.rrd", "config.toml"] {
        assert!(dir.join("out").join(f).is_file(), "{f}");
    }
    // The second run finds every artifact in the cache: no new folder appears.
    let count = || walk(&dir.join("cache"));
    let before = count();
    let second = run();
    assert!(second.status.success());
    assert_eq!(count(), before);
    let _ = std::fs::remove_dir_all(&dir);
}

fn walk(dir: &std::path::Path) -> usize {
    std::fs::read_dir(dir)
        .map_or(0, |rd| rd.flatten().map(|e| if e.path().is_dir() { 1 + walk(&e.path()) } else { 1 }).sum())
}
