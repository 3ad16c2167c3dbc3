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
    // One choice of positives: its rows alone, from the same cache, and no filter's effect.
    let filtered_only = dir.join("filtered.toml");
    let text = std::fs::read_to_string(&path).unwrap() + "positives = [\"filtered\"]\n";
    std::fs::write(&filtered_only, text).unwrap();
    let third = Command::new(env!("CARGO_BIN_EXE_table1")).arg(&filtered_only).output().unwrap();
    assert!(third.status.success(), "{}", String::from_utf8_lossy(&third.stderr));
    let md = std::fs::read_to_string(dir.join("out/table1.md")).unwrap();
    assert!(md.contains("| mug | filtered | 4 | 8 |") && !md.contains("unfiltered"), "{md}");
    assert!(!md.contains("filtered minus unfiltered"), "{md}");
    assert_eq!(count(), before);
    let _ = std::fs::remove_dir_all(&dir);
}

fn walk(dir: &std::path::Path) -> usize {
    std::fs::read_dir(dir)
        .map_or(0, |rd| rd.flatten().map(|e| if e.path().is_dir() { 1 + walk(&e.path()) } else { 1 }).sum())
}

#[test]
fn a_table_config_with_a_field_out_of_its_domain_is_refused_before_any_work() {
    let dir = std::env::temp_dir().join(format!("ngdf-table-configs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cache = dir.join("cache");
    let good = format!(
        "seed = 1\nout = \"{out}\"\ncache = \"{cache}\"\nfamilies = [\"mug\"]\nobject_seeds = [0]\ncandidates = 120\n\
         queries = 3000\nviews = 1\nnear_fraction = 0.5\nepochs = 1\nepoch_samples = 1000\nbatch = 64\nlr = 1e-3\nlr_final_fraction = 0.1\nlayers = 2\nhidden = 32\n\
         eval_queries = 2\nlevelset_steps = 20\npositives = [\"filtered\", \"all\"]\n",
        out = dir.join("out").display(),
        cache = cache.display()
    );
    // (field, its bad value, a fragment of the error).
    let cases = [
        ("families", "[]", "lists no family"),
        ("object_seeds", "[]", "lists no object"),
        ("candidates", "0", "candidate count"),
        ("queries", "0", "at least 1"),
        ("views", "0", "training views"),
        ("near_fraction", "1.5", "near fraction"),
        ("epochs", "0", "epochs"),
        ("epoch_samples", "0", "epoch_samples"),
        ("batch", "0", "batch"),
        ("lr", "-0.001", "lr"),
        ("lr_final_fraction", "0", "lr_final_fraction"),
        ("layers", "0", "NGDF config"),
        ("hidden", "1000000000", "hidden units"),
        ("eval_queries", "0", "eval_queries"),
        ("levelset_steps", "0", "level-set steps"),
        ("positives", "[]", "no model would be trained"),
        ("positives", "[\"all\", \"filtered\", \"all\"]", "names All twice"),
    ];
    for (field, value, fragment) in cases {
        let text: String = good
            .lines()
            .map(|l| {
                if l.starts_with(&format!("{field} =")) {
                    format!("{field} = {value}")
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n");
        let path = dir.join(format!("{field}.toml"));
        std::fs::write(&path, text).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_table1")).arg(&path).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{field} = {value} was accepted");
        assert!(
            stderr.contains(fragment)
                && stderr.contains(path.to_str().unwrap())
                && !stderr.contains("panicked"),
            "{field} = {value}: {stderr}"
        );
        assert!(!cache.exists(), "{field} = {value}: work started before the check");
    }
    // Table II: a bad reach option and an empty method list, before any trial.
    let t1 = dir.join("t1.toml");
    std::fs::write(&t1, &good).unwrap();
    for (body, fragment) in [
        ("methods = []\n", "list no method"),
        ("methods = [\"ngdf\"]\n[reach]\norientations = 0\n", "orientations"),
    ] {
        let path = dir.join("t2.toml");
        let text = format!(
            "table1 = \"{}\"\npositives = \"filtered\"\nout = \"{}\"\nsplit = \"development\"\n{body}",
            t1.display(),
            dir.join("out2").display()
        );
        std::fs::write(&path, text).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_table2")).arg(&path).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && stderr.contains(fragment), "{body}: {stderr}");
        assert!(!cache.exists() && !dir.join("out2").exists(), "{body}: work started before the check");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_encoder_experiments_config_is_the_recipe_the_library_defaults_to() {
    use ngdf::model::pretrain::artifact::PretrainConfig;
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/experiments/configs/encoder/encoder.toml"
    ))
    .unwrap();
    let config: PretrainConfig = toml::from_str(&text).unwrap();
    assert_eq!(config, PretrainConfig::default());
    config.check().unwrap();
    // A misspelt field is an error, not a silent default.
    let e =
        toml::from_str::<PretrainConfig>(&text.replace("eval_every", "eval_evry")).unwrap_err().to_string();
    assert!(e.contains("eval_evry"), "{e}");
}

#[test]
fn the_realworld_program_resumes_a_killed_run_without_losing_or_repeating_a_trial() {
    let dir = std::env::temp_dir().join(format!("ngdf-realworld-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let t1 = tiny_bottle_table1(&dir);
    // The detector's baseline alone (no field to train), one procedural bottle, two trials under
    // each sensing condition.
    let config = dir.join("rw.toml");
    std::fs::write(
        &config,
        format!(
            "table1 = \"{}\"\nencoder = \"experiments/results/encoder_fused\"\nout = \"{}\"\nresults = \"{}\"\nsplit = \"development\"\n\
             trials = 2\nsensing = [\"noisy\", \"clean\"]\nbaselines = [\"b1\"]\nfield_methods = []\nfields = []\n\
             [[objects]]\nfamily = \"bottle\"\nseed = 0\n",
            t1.display(),
            dir.join("out").display(),
            dir.join("results").display()
        ),
    )
    .unwrap();
    let run = || Command::new(env!("CARGO_BIN_EXE_realworld")).arg(&config).output().unwrap();
    let first = run();
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    let csv = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4, "{csv}");
    let md = std::fs::read_to_string(dir.join("results.md")).unwrap();
    assert!(
        md.contains("Split: **development**") && md.contains("at commit") && md.contains("noise-free"),
        "{md}"
    );
    // A kill in the middle of writing the last trial: its line is cut short. The rerun runs that
    // trial again and nothing else, and the table is the same.
    let journal = dir.join("out/trials.jsonl");
    let text = std::fs::read_to_string(&journal).unwrap();
    let keep = text.trim_end().rfind('\n').unwrap() + 1;
    std::fs::write(&journal, format!("{}{}", &text[..keep], &text[keep..keep + 20])).unwrap();
    let second = run();
    assert!(second.status.success(), "{}", String::from_utf8_lossy(&second.stderr));
    let again = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    assert_eq!(again.lines().count(), 1 + 4, "{again}");
    let rows = |s: &str| {
        let mut v: Vec<String> =
            s.lines().map(|l| l.split(',').take(11).collect::<Vec<_>>().join(",")).collect();
        v.sort();
        v
    };
    assert_eq!(rows(&again), rows(&csv), "the resumed trial must come out as it did");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_table2_program_resumes_a_killed_run_and_refuses_a_journal_of_another_config() {
    let dir = std::env::temp_dir().join(format!("ngdf-table2-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let t1 = tiny_bottle_table1(&dir);
    // The detector's baseline under both cameras (its noisy row reads the noisy floating cloud)
    // and O1, which reads none and runs once: two orientations, 2 x 2 + 2 trials.
    let text = format!(
        "table1 = \"{}\"\npositives = \"filtered\"\nout = \"{}\"\nsplit = \"test\"\nmethods = [\"o1\", \"b1\"]\n\
         sensing = [\"clean\", \"noisy\"]\n[reach]\norientations = 2\n",
        t1.display(),
        dir.join("out").display()
    );
    let config = dir.join("t2.toml");
    std::fs::write(&config, &text).unwrap();
    let run = || Command::new(env!("CARGO_BIN_EXE_table2")).arg(&config).output().unwrap();
    let first = run();
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    let csv = std::fs::read_to_string(dir.join("out/trials.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 6, "{csv}");
    assert!(csv.lines().skip(1).all(|l| l.ends_with(",test")), "every trial names its split: {csv}");
    assert_eq!(csv.matches(",noisy,").count(), 2, "B1's noisy row only: {csv}");
    let md = std::fs::read_to_string(dir.join("out/table2.md")).unwrap();
    assert!(md.contains("Split: **test** (rotation seed 100)") && md.contains("(privileged)"), "{md}");
    // A kill in the middle of the last trial's line: the rerun runs that trial again, nothing
    // else, and the trials come out the same.
    let journal = dir.join("out/trials.jsonl");
    let lines = std::fs::read_to_string(&journal).unwrap();
    let keep = lines.trim_end().rfind('\n').unwrap() + 1;
    std::fs::write(&journal, format!("{}{}", &lines[..keep], &lines[keep..keep + 20])).unwrap();
    let second = run();
    assert!(second.status.success(), "{}", String::from_utf8_lossy(&second.stderr));
    let again = std::fs::read_to_string(dir.join("out/trials.csv")).unwrap();
    // Every column but the plan time (it is measured again for the trial run again).
    let rows = |s: &str| -> Vec<String> {
        s.lines()
            .map(|l| {
                l.split(',')
                    .enumerate()
                    .filter(|(i, _)| *i != 13)
                    .map(|(_, c)| c)
                    .collect::<Vec<_>>()
                    .join(",")
            })
            .collect()
    };
    assert_eq!(rows(&again), rows(&csv));
    // The same folder under another config is refused, naming both.
    std::fs::write(&config, text.replace("orientations = 2", "orientations = 3")).unwrap();
    let third = run();
    let err = String::from_utf8_lossy(&third.stderr);
    assert!(
        !third.status.success() && err.contains("trials.jsonl") && err.contains("another config"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A tiny Table I config of one procedural bottle in `dir` (its cache and results there too).
fn tiny_bottle_table1(dir: &std::path::Path) -> std::path::PathBuf {
    let t1 = dir.join("t1.toml");
    std::fs::write(
        &t1,
        format!(
            "seed = 1\nout = \"{out}\"\ncache = \"{cache}\"\nfamilies = [\"bottle\"]\nobject_seeds = [0]\ncandidates = 40\n\
             queries = 3000\nviews = 1\nnear_fraction = 0.5\nepochs = 1\nepoch_samples = 1000\nbatch = 64\nlr = 1e-3\nlr_final_fraction = 0.1\nlayers = 2\nhidden = 32\n\
             eval_queries = 2\nlevelset_steps = 20\n",
            out = dir.join("t1out").display(),
            cache = dir.join("cache").display()
        ),
    )
    .unwrap();
    t1
}

#[test]
fn the_intra_category_program_refuses_held_out_objects_or_orientations_of_another_split() {
    let dir = std::env::temp_dir().join(format!("ngdf-intra-split-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let base = std::fs::read_to_string(
        root.join("experiments/configs/intra_category/intra_category_14_8x512_test.toml"),
    )
    .unwrap();
    // (what is edited, into what, a fragment of the error).
    let cases = [
        ("held_out = [100, 101, 102, 103, 104]", "held_out = [60, 100]", "seed 60 is not of the test split"),
        (
            "rotation_seed = 100",
            "rotation_seed = 7",
            "rotation_seed = 7 is the split's to choose (100 for test)",
        ),
        ("split = \"test\"", "split = \"development\"", "seed 100 is not of the development split"),
    ];
    for (from, to, fragment) in cases {
        assert!(base.contains(from), "{from}");
        let path = dir.join("config.toml");
        std::fs::write(&path, base.replace(from, to)).unwrap();
        let out =
            Command::new(env!("CARGO_BIN_EXE_intra_category")).arg(&path).current_dir(root).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && stderr.contains(fragment), "{to}: {stderr}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
