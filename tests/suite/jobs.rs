//! Shards of a plan (`ngdf::jobs`): idempotent and atomic shards, a merge that refuses what is
//! unfinished and names it, the same bytes from any order of shards, the Slurm script, Table I's
//! config as a plan. (The Ray executor against the local one, with faults: tools/cluster/ray_test.sh,
//! run by scripts/test.sh.)

use std::path::{Path, PathBuf};

use ngdf::io::Artifact;
use ngdf::jobs::slurm::{SlurmOptions, script};
use ngdf::jobs::{JobConfig, MergedRun, Plan, ShardOutcome, merge, receipt_path, run_local, run_shard};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ngdf-jobs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Two family members and an imported mesh (a mug's mesh written as a file), a few candidates and
/// a small training set each.
fn config(mesh: &Path) -> JobConfig {
    let text = format!(
        r#"
seed = 0
candidates = 24
positives = ["filtered", "all"]
train_seeds = [0, 1]
[[objects]]
family = "bottle"
seeds = [5]
[[objects]]
family = "bowl"
seeds = [5]
[[objects]]
mesh = "{}"
mass_kg = 0.3
[dataset]
queries = 600
views = 1
near_fraction = 0.5
eval_queries = 4
[train]
layers = 2
hidden = 16
epochs = 1
epoch_samples = 600
batch = 100
lr = 1e-3
lr_final_fraction = 1.0
"#,
        mesh.display()
    );
    JobConfig::from_toml(&text, "test config").unwrap()
}

fn mesh_file(root: &Path) -> PathBuf {
    let (asset, dir) = ngdf::pipeline::object(&root.join("source"), ngdf::objects::Family::Mug, 5).unwrap();
    let path = root.join("cup.obj");
    std::fs::copy(dir.join("mesh.obj"), &path).unwrap();
    assert!(!asset.mesh.vertices.is_empty());
    path
}

#[test]
fn shards_run_once_the_merge_refuses_an_unfinished_or_failed_shard_and_any_order_merges_to_the_same_bytes() {
    let root = scratch("merge");
    let mesh = mesh_file(&root);
    let config = config(&mesh);
    let plan = Plan::new(&config).unwrap();
    assert_eq!(
        plan.shards.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(),
        ["bottle_5", "bowl_5", "cup"]
    );

    // In order, by the local executor.
    let a = root.join("a");
    plan.write(&a, false).unwrap();
    let results = run_local(&a, &plan, &mut |_, _| {});
    assert!(results.iter().all(|r| matches!(r, Ok(ShardOutcome::Ran(_)))), "{results:?}");
    let receipt = results[2].as_ref().unwrap().receipt().clone();
    assert_eq!(receipt.trials, 24);
    assert_eq!(receipt.datasets.len(), 2, "one training set per choice of positives");
    assert_eq!(receipt.models.len(), 4, "one field per training set and training seed");
    // Run again: nothing to do, the same receipt.
    match run_shard(&a, &plan, 2, &mut |_| {}).unwrap() {
        ShardOutcome::AlreadyDone(r) => assert_eq!(r, receipt),
        other => panic!("a finished shard ran again: {other:?}"),
    }
    let (merged_a, out_a) = merge(&a, &plan).unwrap();
    assert_eq!(merged_a.manifest.trials, 72);
    assert_eq!(MergedRun::load(&out_a).unwrap(), merged_a);

    // In another folder, in reverse order, with shard 0 unfinished and shard 2's input edited.
    let b = root.join("b");
    plan.write(&b, false).unwrap();
    let original = std::fs::read(&mesh).unwrap();
    std::fs::write(&mesh, [original.clone(), b"# edited\n".to_vec()].concat()).unwrap();
    assert!(run_shard(&b, &plan, 2, &mut |_| {}).is_err());
    run_shard(&b, &plan, 1, &mut |_| {}).unwrap();
    let e = merge(&b, &plan).unwrap_err().to_string();
    assert!(e.contains("2 of 3 shards are not finished"), "{e}");
    assert!(e.contains("shard 0 (bottle_5): no receipt"), "{e}");
    assert!(e.contains("shard 2 (cup): failed") && e.contains("changed since the plan"), "{e}");
    assert!(!b.join("merged").join("merged.json").exists(), "a refused merge writes nothing");

    // The input restored, the rest run: the same bytes as the first folder's.
    std::fs::write(&mesh, &original).unwrap();
    run_shard(&b, &plan, 2, &mut |_| {}).unwrap();
    run_shard(&b, &plan, 0, &mut |_| {}).unwrap();
    assert!(!ngdf::jobs::error_path(&b, 2).exists(), "a shard that succeeds clears its old error");
    let (_, out_b) = merge(&b, &plan).unwrap();
    let read = |dir: &Path, f: &str| std::fs::read(dir.join(f)).unwrap();
    assert!(read(&out_a, "grasps.parquet") == read(&out_b, "grasps.parquet"), "merged grasps differ");
    assert_eq!(
        std::fs::read_to_string(out_a.join("merged.json")).unwrap(),
        std::fs::read_to_string(out_b.join("merged.json")).unwrap()
    );

    // An error left by another attempt does not outweigh a sound receipt.
    std::fs::write(ngdf::jobs::error_path(&b, 0), "a concurrent attempt failed").unwrap();
    merge(&b, &plan).unwrap();

    // A receipt whose artifact was changed afterwards is not merged.
    let r: ngdf::jobs::Receipt = ngdf::io::read_json(receipt_path(&b, 1)).unwrap();
    let table = plan.store(&b).join(&r.grasps.dir).join("grasps.parquet");
    std::fs::write(&table, b"not a table").unwrap();
    let e = merge(&b, &plan).unwrap_err().to_string();
    assert!(
        e.contains("shard 1 (bowl_5): its artifacts do not verify") && e.contains("grasps.parquet"),
        "{e}"
    );

    // Another config in a planned folder is refused; the same one is accepted.
    plan.write(&a, false).unwrap();
    let mut other = config.clone();
    other.candidates = 25;
    let e = Plan::new(&other).unwrap().write(&a, false).unwrap_err().to_string();
    assert!(e.contains("holds another plan"), "{e}");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_config_with_a_fault_is_refused_naming_the_field() {
    let bad = |text: &str, needle: &str| {
        let e = JobConfig::from_toml(text, "t").unwrap_err().to_string();
        assert!(e.contains(needle), "{needle}: {e}");
    };
    bad("seed = 0\ncandidates = 10\nobjects = []\n", "lists no object");
    bad("seed = 0\ncandidates = 0\n[[objects]]\nfamily = \"mug\"\nseeds = [0]\n", "count");
    bad("seed = 0\ncandidates = 10\n[[objects]]\nfamily = \"mug\"\nseeds = []\n", "lists no seed");
    bad("seed = 0\ncandidates = 10\n[[objects]]\nfamily = \"mug\"\nseed = [1]\n", "unknown field `seed`");
    bad(
        "seed = 0\ncandidates = 10\n[[objects]]\nfamily = \"mug\"\nseeds = [1]\nmesh = \"a.obj\"\n",
        "objects[0]",
    );
    bad("seed = 0\ncandidates = 10\n[[objects]]\nmesh = \"a.obj\"\nscale = -1.0\n", "scale -1");
    bad(
        "seed = 0\ncandidates = 10\n[[objects]]\nfamily = \"mug\"\nseeds = [1]\n[train]\nlayers = 2\nhidden = 8\nepochs = 1\nepoch_samples = 10\nbatch = 5\nlr = 1e-3\nlr_final_fraction = 1.0\n",
        "needs a `dataset`",
    );
    bad("seed = 0\ncandidates = 10\nbatch = 3\n[[objects]]\nfamily = \"mug\"\nseeds = [0]\n", "batch");
    let twice = "seed = 0\ncandidates = 10\n[[objects]]\nfamily = \"mug\"\nseeds = [0, 0]\n";
    let e = Plan::new(&JobConfig::from_toml(twice, "t").unwrap()).unwrap_err().to_string();
    assert!(e.contains("names object mug_0 twice"), "{e}");
    let missing = "seed = 0\ncandidates = 10\n[[objects]]\nmesh = \"/nonexistent/cup.obj\"\n";
    let e = Plan::new(&JobConfig::from_toml(missing, "t").unwrap()).unwrap_err().to_string();
    assert!(e.contains("/nonexistent/cup.obj"), "{e}");
}

#[test]
fn table_ones_config_plans_its_objects_training_sets_and_models_into_its_cache() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/configs/table1/table1.toml");
    let t1 = ngdf::pipeline::table1::Table1Config::from_toml(
        &std::fs::read_to_string(&path).unwrap(),
        "table1.toml",
    )
    .unwrap();
    let config = JobConfig::from_table1(&t1).unwrap();
    let plan = Plan::new(&config).unwrap();
    assert_eq!(plan.shards.len(), 9, "three objects of each of three families");
    assert_eq!(config.store.as_deref(), Some(Path::new("runs/cache")));
    let specs = config.specs();
    assert_eq!(specs.len(), 2);
    assert_eq!(specs[0].positives, ngdf::grasps::Positives::Filtered);
    assert_eq!(specs[1].positives, ngdf::grasps::Positives::All);
    // The same settings the table1 program builds with, so that the shards fill its cache.
    for (spec, p) in specs.iter().zip([ngdf::grasps::Positives::Filtered, ngdf::grasps::Positives::All]) {
        assert_eq!(*spec, t1.training_set_options(p));
    }
    assert_eq!(config.candidate_options(), t1.candidate_options());
    let train = config.train.unwrap();
    assert_eq!(train.arch(), t1.arch());
    assert_eq!(config.train_seeds(), t1.train_seeds());
    for s in t1.train_seeds() {
        assert_eq!(train.train_options(s), t1.train_options(s));
    }
    // Every committed Table I config (the variants extend table1.toml) and the job example read and check.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/configs/table1");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("table1") && n.ends_with(".toml"))
        .collect();
    names.sort();
    assert!(names.iter().any(|n| n == "table1.toml") && names.len() > 1, "{names:?}");
    for name in &names {
        let text = ngdf::io::read_toml_text(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let t = ngdf::pipeline::table1::Table1Config::from_toml(&text, name)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        Plan::new(&JobConfig::from_table1(&t).unwrap()).unwrap();
    }
    let example = JobConfig::from_toml(
        &std::fs::read_to_string(dir.join("../jobs/jobs_example.toml")).unwrap(),
        "example",
    );
    assert_eq!(Plan::new(&example.unwrap()).unwrap().shards.len(), 3);
}

#[test]
fn the_slurm_script_runs_each_shard_of_the_array_with_its_logs_and_retries() {
    let config = JobConfig::from_toml(
        "seed = 0\ncandidates = 10\n[[objects]]\nfamily = \"mug\"\nseeds = [0, 1, 2, 3]\n",
        "t",
    )
    .unwrap();
    let plan = Plan::new(&config).unwrap();
    let options = SlurmOptions {
        ngdf: "/opt/ngdf/bin/ngdf".into(),
        cpus_per_task: 4,
        max_parallel: Some(2),
        partition: Some("cpu".into()),
        attempts: 3,
        ..SlurmOptions::default()
    };
    let s = script(Path::new("/shared/plans/it's here"), &plan, &options).unwrap();
    for line in [
        "#!/bin/bash\n",
        "#SBATCH --array=0-3%2\n",
        "#SBATCH --cpus-per-task=4\n",
        "#SBATCH --partition=cpu\n",
        "#SBATCH --error=/shared/plans/it's here/logs/shard-%a.stderr\n",
        "#SBATCH --requeue\n",
        "export RAYON_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\"\n",
        "for attempt in $(seq 1 3); do\n",
        "    '/opt/ngdf/bin/ngdf' jobs shard '/shared/plans/it'\\''s here' --index \"$SLURM_ARRAY_TASK_ID\" && exit 0\n",
    ] {
        assert!(s.contains(line), "{line:?} missing from:\n{s}");
    }
    assert!(s.trim_end().ends_with("exit 1"), "a task that fails every attempt fails:\n{s}");
    let zero = SlurmOptions { attempts: 0, ..SlurmOptions::default() };
    assert!(script(Path::new("/p"), &plan, &zero).is_err());
}

#[test]
fn the_clis_toolkit_recipe_is_table_ones_config() {
    // One default per setting: `ngdf dataset build` and `ngdf model train` default to the
    // settings the committed Table I stands on, read here from its config.
    use ngdf::pipeline::recipe::Recipe;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/configs/table1/table1.toml");
    let t1 = ngdf::pipeline::table1::Table1Config::from_toml(
        &ngdf::io::read_toml_text(&path).unwrap(),
        "table1.toml",
    )
    .unwrap();
    let (d, m) = (Recipe::Toolkit.data(), Recipe::Toolkit.model());
    assert_eq!(
        (d.queries, d.views, d.near_fraction, d.clearance_m),
        (t1.queries, t1.views, t1.near_fraction, t1.clearance_m)
    );
    assert_eq!((m.layers, m.hidden, m.pose_input), (t1.layers, t1.hidden, t1.pose_input));
    assert_eq!(
        (m.epochs, m.epoch_samples, m.batch, m.lr, m.cosine_to, m.warmup_steps),
        (t1.epochs, Some(t1.epoch_samples), t1.batch, t1.lr, Some(t1.lr_final_fraction), t1.warmup_steps)
    );
    // And the training it gives is Table I's first seed's.
    let seed = t1.train_seeds()[0];
    assert_eq!(m.train_options(seed), t1.train_options(seed));
}

#[test]
fn a_plan_edited_by_hand_after_it_was_made_is_refused_as_stale_naming_its_shard() {
    let dir = scratch("edited");
    let config = JobConfig::from_toml(
        "seed = 0\ncandidates = 40\n[[objects]]\nfamily = \"mug\"\nseeds = [0, 1]\n",
        "t",
    )
    .unwrap();
    Plan::new(&config).unwrap().write(&dir, false).unwrap();
    assert_eq!(Plan::load(&dir).unwrap().shards.len(), 2);
    // The probe's edit: the config's candidates changed in plan.json after the plan was made.
    let path = dir.join("plan.json");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("\"candidates\": 40"), "{text}");
    std::fs::write(&path, text.replacen("\"candidates\": 40", "\"candidates\": 41", 1)).unwrap();
    let e = Plan::load(&dir).unwrap_err();
    assert!(matches!(e, ngdf::Error::Stale { .. }), "{e:?}");
    let e = e.to_string();
    assert!(e.contains("plan.json") && e.contains("shard 0 (mug_0)") && e.contains("--replace"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_receipt_forged_from_another_plan_or_with_edited_counts_is_refused_and_the_totals_are_the_tables() {
    let root = scratch("forged");
    let plan_of = |seed: u64| {
        let text = format!("seed = {seed}\ncandidates = 12\n[[objects]]\nfamily = \"mug\"\nseeds = [0]\n");
        Plan::new(&JobConfig::from_toml(&text, "t").unwrap()).unwrap()
    };
    let (p, q) = (plan_of(0), plan_of(1));
    let (dir_p, dir_q) = (root.join("p"), root.join("q"));
    p.write(&dir_p, false).unwrap();
    q.write(&dir_q, false).unwrap();
    for (dir, plan) in [(&dir_p, &p), (&dir_q, &q)] {
        assert!(run_local(dir, plan, &mut |_, _| {}).iter().all(|r| r.is_ok()));
    }
    let (merged, _) = merge(&dir_p, &p).unwrap();
    let table =
        ngdf::grasps::GraspTable::load(p.store(&dir_p).join(&merged.manifest.shards[0].grasps.dir)).unwrap();
    assert_eq!(merged.manifest.trials, table.records.len());
    assert_eq!(merged.manifest.held, table.records.iter().filter(|r| r.success).count());
    let own: ngdf::jobs::Receipt = ngdf::io::read_json(receipt_path(&dir_p, 0)).unwrap();
    let refused = |what: &str, fragments: &[&str]| {
        let e = merge(&dir_p, &p).unwrap_err().to_string();
        for f in fragments {
            assert!(e.contains(f), "{what}: {e}");
        }
        assert!(run_shard(&dir_p, &p, 0, &mut |_| {}).is_err(), "{what}: a shard took it as done");
    };
    let copy = |from: &Path, to: &Path| {
        std::fs::create_dir_all(to).unwrap();
        for f in std::fs::read_dir(from).unwrap().flatten() {
            if f.path().is_file() {
                std::fs::copy(f.path(), to.join(f.file_name())).unwrap();
            }
        }
    };

    // The probe's forgery: the other plan's receipt under this plan's key, its folders copied in.
    let theirs: ngdf::jobs::Receipt = ngdf::io::read_json(receipt_path(&dir_q, 0)).unwrap();
    assert_ne!(theirs.grasps.dir, own.grasps.dir, "the stages are content-keyed");
    copy(&q.store(&dir_q).join(&theirs.grasps.dir), &p.store(&dir_p).join(&theirs.grasps.dir));
    let forged = ngdf::jobs::Receipt { key: own.key.clone(), ..theirs.clone() };
    ngdf::io::write_json(receipt_path(&dir_p, 0), &forged).unwrap();
    refused(
        "forged",
        &["shard 0 (mug_0)", "grasp table", "where the shard's inputs make", "not this plan's"],
    );

    // The same, its folder moved to the name this plan's inputs give: its manifest says otherwise.
    let moved = p.store(&dir_p).join(&own.grasps.dir);
    std::fs::rename(&moved, root.join("own_grasps")).unwrap();
    copy(&q.store(&dir_q).join(&theirs.grasps.dir), &moved);
    let renamed = ngdf::jobs::Receipt {
        grasps: ngdf::jobs::ArtifactRef { dir: own.grasps.dir.clone(), ..theirs.grasps.clone() },
        ..forged
    };
    ngdf::io::write_json(receipt_path(&dir_p, 0), &renamed).unwrap();
    refused("renamed", &["sampled for other inputs"]);
    std::fs::remove_dir_all(&moved).unwrap();
    std::fs::rename(root.join("own_grasps"), &moved).unwrap();

    // This plan's receipt with its counts edited.
    let edited = ngdf::jobs::Receipt { held: own.held + 1, ..own.clone() };
    ngdf::io::write_json(receipt_path(&dir_p, 0), &edited).unwrap();
    refused("edited counts", &[&format!("{} held", own.held + 1), "its grasp table holds"]);

    // Restored, it merges; a copy of its table whose manifest's counts were edited does not load.
    ngdf::io::write_json(receipt_path(&dir_p, 0), &own).unwrap();
    merge(&dir_p, &p).unwrap();
    let counts = root.join("counts");
    copy(&moved, &counts);
    let manifest = counts.join("manifest.json");
    let mut json: serde_json::Value = ngdf::io::read_json(&manifest).unwrap();
    json["summary"]["positives"] = serde_json::json!(own.held + 3);
    ngdf::io::write_json(&manifest, &json).unwrap();
    let e = ngdf::grasps::GraspTable::load(&counts).unwrap_err().to_string();
    assert!(
        e.contains("summary is not its table's")
            && e.contains(&format!("{} positives recorded", own.held + 3)),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&root);
}
