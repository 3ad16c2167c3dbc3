//! The reliability probe's defects (a first probe of the CLI: 222 cases of bad input, interruptions and huge numbers) as a table: each
//! case the command a careless or unlucky user typed, and what the toolkit must do now (refuse
//! it with an error naming the input and the fault, or do it right). The probe's verdict for
//! each (SILENT: nonsense accepted and run; LOST: finished work replaced) is beside it; a case
//! that regresses fails with the command and what came back. One fixture (a mug, its grasps, a
//! training set and a model; a bottle and its set for the wrong-object case) serves every case.

use std::path::{Path, PathBuf};
use std::process::Command;

struct Fixture {
    dir: PathBuf,
}

impl Fixture {
    fn path(&self, name: &str) -> String {
        self.dir.join(name).display().to_string()
    }
}

fn ngdf(args: &[String]) -> (bool, String) {
    // With backtraces on, as the probe ran: an error must still be one message, not a trace.
    let out = Command::new(env!("CARGO_BIN_EXE_ngdf"))
        .args(args)
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("run ngdf");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    (out.status.success(), text)
}

fn must(args: &[&str]) {
    let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    let (ok, text) = ngdf(&args);
    assert!(ok, "fixture step {args:?} failed: {text}");
}

fn fixture(dir: &Path) -> Fixture {
    let f = Fixture { dir: dir.to_path_buf() };
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    for (family, name) in [("mug", "mug"), ("bottle", "bottle")] {
        must(&["object", "make", "--family", family, "--seed", "0", "--out", &f.path(name)]);
        must(&[
            "grasps",
            "relabel",
            &f.path(name),
            "--count",
            "40",
            "--out",
            &f.path(&format!("{name}_grasps")),
        ]);
        must(&[
            "dataset",
            "build",
            "--object",
            &f.path(name),
            "--grasps",
            &f.path(&format!("{name}_grasps")),
            "--out",
            &f.path(&format!("{name}_set")),
            "--queries",
            "2000",
            "--shard-rows",
            "1000",
            "--eval-queries",
            "5",
            "--views",
            "2",
            "--positives",
            "all",
        ]);
    }
    must(&[
        "model",
        "train",
        "--data",
        &f.path("mug_set"),
        "--out",
        &f.path("mug_model"),
        "--epochs",
        "1",
        "--epoch-samples",
        "512",
        "--layers",
        "2",
        "--hidden",
        "32",
    ]);
    let mjcf = |ts: &str, z: &str| {
        format!(
            "<mujoco><option timestep=\"{ts}\"/><worldbody><body pos=\"0 0 {z}\"><freejoint/><geom size=\"0.05\"/></body></worldbody></mujoco>"
        )
    };
    std::fs::write(dir.join("zerots.xml"), mjcf("0", "1")).unwrap();
    std::fs::write(dir.join("negts.xml"), mjcf("-0.01", "1")).unwrap();
    std::fs::write(dir.join("hugepos.xml"), mjcf("0.002", "1e300")).unwrap();
    // Three grasps, no header: the hand 0.3 m above the mug, turned about z.
    let row = |a: f64| {
        let (c, s) = (a.cos(), a.sin());
        format!("{c},{},0,0,{s},{c},0,0,0,0,1,0.3,0,0,0,1\n", -s)
    };
    std::fs::write(dir.join("noheader.csv"), [row(0.0), row(0.5), row(1.0)].concat()).unwrap();
    f
}

/// What a case must come to.
enum Expect {
    /// Refused (non-zero exit), the message holding every fragment.
    Refused(&'static [&'static str]),
    /// Done (exit 0), the output holding every fragment.
    Done(&'static [&'static str]),
}

#[test]
fn every_defect_the_probe_found_is_refused_by_name_or_done_right() {
    let dir = std::env::temp_dir().join(format!("ngdf-probe-{}", std::process::id()));
    let f = fixture(&dir);
    let p = |name: &str| f.path(name);
    let train = |extra: &[&str], out: &str| -> Vec<String> {
        let mut a: Vec<String> =
            ["model", "train", "--data", &p("mug_set"), "--out", &p(out), "--epochs", "1"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        let defaults = ["--epoch-samples", "512", "--layers", "2", "--hidden", "32"];
        for pair in defaults.chunks(2) {
            if !extra.contains(&pair[0]) && !extra.iter().any(|e| e.starts_with(&format!("{}=", pair[0]))) {
                a.extend(pair.iter().map(|s| s.to_string()));
            }
        }
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    // `eval levelset` of a model on a set and an object, `queries` queries into `out`.
    let eval_of =
        |model: &str, data: &str, object: &str, queries: &str, out: &str, extra: &[&str]| -> Vec<String> {
            let mut a: Vec<String> = [
                "eval",
                "levelset",
                "--model",
                model,
                "--data",
                data,
                "--object",
                object,
                "--queries",
                queries,
                "--out",
                out,
            ]
            .iter()
            .map(|s| s.to_string())
            .collect();
            a.extend(extra.iter().map(|s| s.to_string()));
            a
        };
    let eval =
        |extra: &[&str]| eval_of(&p("mug_model"), &p("mug_set"), &p("mug"), "3", &p("eval_out"), extra);
    let args = |a: &[&str]| -> Vec<String> { a.iter().map(|s| s.to_string()).collect() };
    // A copy of the set whose manifest claims another row count for a shard.
    copy_folder(
        &dir.join("mug_set"),
        &dir.join("rows_set"),
        &replace_in("manifest.json", "\"rows\": 1000", "\"rows\": 999999"),
    );
    let rows_set = dir.join("rows_set");
    // A copy of the model whose description claims another width than its tensors.
    copy_folder(
        &dir.join("mug_model"),
        &dir.join("arch_model"),
        &replace_in("model.json", "\"hidden\": 32", "\"hidden\": 16"),
    );
    let arch_model = dir.join("arch_model");
    let big = "1000000000000";
    // A copy of the mug with one convex part (the geometry MuJoCo simulates) swapped for another.
    let other_part = std::fs::read(dir.join("mug/part_001.obj")).unwrap();
    copy_folder(&dir.join("mug"), &dir.join("mug_swapped"), &|name, b| {
        Some(if name == "part_000.obj" { other_part.clone() } else { b })
    });
    let swapped = dir.join("mug_swapped");
    // A finished training set with one shard copied over another (valid Parquet, wrong rows),
    // and one with a shard truncated: what the probe's rebuild re-blessed and then trained on.
    let first_shard = std::fs::read(dir.join("mug_set/queries_000.parquet")).unwrap();
    copy_folder(&dir.join("mug_set"), &dir.join("set_swapped"), &|name, b| {
        Some(if name == "queries_001.parquet" { first_shard.clone() } else { b })
    });
    copy_folder(&dir.join("mug_set"), &dir.join("set_truncated"), &|name, b| {
        Some(if name == "queries_001.parquet" { b[..b.len() / 2].to_vec() } else { b })
    });
    // Models with their tensors truncated, without their description, with another depth.
    let model_variant =
        |name: &str, edit: FileEdit<'_>| copy_folder(&dir.join("mug_model"), &dir.join(name), edit);
    model_variant("mt_trunc", &|f, b| {
        Some(if f.ends_with(".safetensors") { b[..b.len() / 2].to_vec() } else { b })
    });
    model_variant("mt_nojson", &|f, b| (f != "model.json").then_some(b));
    model_variant("mt_layers", &replace_in("model.json", "\"layers\": 2", "\"layers\": 3"));
    // The training log edited (one loss of its Parquet bytes changed: still a readable file).
    model_variant("mt_log", &|f, mut b| {
        if f.starts_with("train_log") {
            let i = b.len() / 2;
            b[i] ^= 1;
        }
        Some(b)
    });
    let build = |out: &str, extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> =
            ["dataset", "build", "--object", &p("mug"), "--grasps", &p("mug_grasps"), "--out", &p(out)]
                .iter()
                .map(|s| s.to_string())
                .collect();
        let defaults = ["--queries", "2000", "--eval-queries", "5", "--views", "2"];
        for pair in defaults.chunks(2) {
            if !extra.iter().any(|e| e == &pair[0]) {
                a.extend(pair.iter().map(|s| s.to_string()));
            }
        }
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let mut cases: Vec<(&str, &str, Vec<String>, Expect)> = vec![
        (
            "D_queries0",
            "CLEAR",
            build("d_q0", &["--queries", "0"]),
            Expect::Refused(&["queries", "at least 1"]),
        ),
        (
            "D_shard0",
            "CLEAR",
            build("d_s0", &["--shard-rows", "0"]),
            Expect::Refused(&["shard rows", "at least 1"]),
        ),
        (
            "D_nearNaN",
            "CLEAR",
            build("d_nn", &["--near-fraction", "NaN"]),
            Expect::Refused(&["near fraction", "NaN"]),
        ),
        (
            "D_near2",
            "CLEAR",
            build("d_n2", &["--near-fraction", "2"]),
            Expect::Refused(&["near fraction", "2"]),
        ),
        (
            "D_nearneg",
            "CLEAR",
            build("d_nneg", &["--near-fraction=-0.5"]),
            Expect::Refused(&["near fraction", "-0.5"]),
        ),
        ("D_near1", "OK", build("d_n1", &["--near-fraction", "1"]), Expect::Done(&["d_n1"])),
        ("D_seedmax", "OK", build("d_sm", &["--seed", "18446744073709551615"]), Expect::Done(&["d_sm"])),
        (
            "D_missing_grasps",
            "CLEAR",
            args(&[
                "dataset",
                "build",
                "--object",
                &p("mug"),
                "--grasps",
                &p("nonexist"),
                "--out",
                &p("d_mg"),
            ]),
            Expect::Refused(&["nonexist", "manifest.json"]),
        ),
        (
            "D_grasps_is_object",
            "CLEAR",
            args(&["dataset", "build", "--object", &p("mug"), "--grasps", &p("mug"), "--out", &p("d_go")]),
            Expect::Refused(&["mug", "manifest.json"]),
        ),
        (
            "D_wrong_object",
            "CLEAR",
            args(&[
                "dataset",
                "build",
                "--object",
                &p("bottle"),
                "--grasps",
                &p("mug_grasps"),
                "--out",
                &p("d_wo"),
            ]),
            Expect::Refused(&["grasp table", "another mesh", "bottle_0"]),
        ),
        ("T_lrNaN", "CLEAR", train(&["--lr", "NaN"], "t_lrnan"), Expect::Refused(&["lr", "NaN"])),
        ("T_lrInf", "CLEAR", train(&["--lr", "inf"], "t_lrinf"), Expect::Refused(&["lr", "inf"])),
        ("T_lrHuge", "CLEAR", train(&["--lr", "1e30"], "t_lrhuge"), Expect::Refused(&["lr"])),
        (
            "T2_lr_past_sense",
            "SILENT",
            train(&["--lr", "0.5"], "t_lrhalf"),
            Expect::Refused(&["lr", "0.5", "0.1"]),
        ),
        ("T_batch0", "CLEAR", train(&["--batch", "0"], "t_b0"), Expect::Refused(&["batch", "0"])),
        (
            "T_epochs0",
            "CLEAR",
            args(&["model", "train", "--data", &p("mug_set"), "--out", &p("t_e0"), "--epochs", "0"]),
            Expect::Refused(&["epochs", "0"]),
        ),
        (
            "T_layers0",
            "CLEAR",
            train(&["--layers", "0"], "t_l0"),
            Expect::Refused(&["NGDF config", "0 layers"]),
        ),
        (
            "T_hidden0",
            "CLEAR",
            train(&["--hidden", "0"], "t_h0"),
            Expect::Refused(&["NGDF config", "0 units"]),
        ),
        ("T_cosineNaN", "CLEAR", train(&["--cosine-to", "NaN"], "t_cn"), Expect::Refused(&["cosine", "NaN"])),
        ("T_cosine5", "CLEAR", train(&["--cosine-to", "5"], "t_c5"), Expect::Refused(&["cosine", "5"])),
        (
            "T_missingdata",
            "CLEAR",
            args(&["model", "train", "--data", &p("nonexist"), "--out", &p("t_md")]),
            Expect::Refused(&["nonexist"]),
        ),
        (
            "T_data_is_grasps",
            "CLEAR",
            args(&["model", "train", "--data", &p("mug_grasps"), "--out", &p("t_dg")]),
            Expect::Refused(&["mug_grasps"]),
        ),
        (
            "T_two_objects_noenc",
            "CLEAR",
            args(&["model", "train", "--data", &p("mug_set"), &p("bottle_set"), "--out", &p("t_2o")]),
            Expect::Refused(&["2 training sets", "encoder"]),
        ),
        ("T_resume_nothing", "CLEAR", train(&["--resume"], "t_rn"), Expect::Refused(&["t_rn", "model.json"])),
        (
            "T_encoder_isdata",
            "CLEAR",
            train(&["--encoder", &p("mug_set")], "t_ed"),
            Expect::Refused(&["mug_set", "encoder.json"]),
        ),
        (
            "PE_steps0",
            "CLEAR",
            args(&["model", "pretrain-encoder", "--out", &p("enc0"), "--steps", "0", "--shapes", "1"]),
            Expect::Refused(&["pretraining", "at least 1"]),
        ),
        (
            "PE_shapes0",
            "CLEAR",
            args(&["model", "pretrain-encoder", "--out", &p("encs0"), "--steps", "2", "--shapes", "0"]),
            Expect::Refused(&["pretraining", "at least 1"]),
        ),
        ("E_ok", "REF", eval(&["--steps", "50"]), Expect::Done(&["mug_0"])),
        (
            "T3_epochs_huge (fresh)",
            "RUNAWAY",
            args(&[
                "model",
                "train",
                "--data",
                &p("mug_set"),
                "--out",
                &p("t3_ep"),
                "--epochs",
                "1000000000",
            ]),
            Expect::Refused(&["epochs", "1000000000", "1..=100000"]),
        ),
        (
            "T3_layers_huge (fresh)",
            "ABORT",
            train(&["--layers", "100000"], "t3_l"),
            Expect::Refused(&["NGDF layers", "100000", "1..=64"]),
        ),
        (
            "E3_steps_huge (fresh)",
            "RUNAWAY",
            eval(&["--steps", "1000000000"]),
            Expect::Refused(&["level-set steps", "1..=1000000"]),
        ),
        (
            "P3_pretrain_shapes_huge (fresh)",
            "ABORT",
            args(&["model", "pretrain-encoder", "--shapes", "1000000000", "--out", &p("p3")]),
            Expect::Refused(&["train_shapes", "1..=10000"]),
        ),
        (
            "PL3_out_onto_a_mesh_config (fresh)",
            "LOST",
            args(&["plan", "--model", &p("mug_model"), "--object", &p("mug"), "--out", &p("zerots.xml")]),
            Expect::Refused(&["zerots.xml", "not a plan's record", "would be replaced"]),
        ),
        (
            "R3_rrd_onto_a_mesh_config (fresh)",
            "LOST",
            args(&["robot", "--rrd", &p("negts.xml")]),
            Expect::Refused(&["negts.xml", "not a Rerun recording"]),
        ),
        (
            "T2_log_edited",
            "SILENT",
            eval_of(&p("mt_log"), &p("mug_set"), &p("mug"), "3", &p("e_log"), &[]),
            Expect::Refused(&["mt_log", "train_log-", "log.sha256"]),
        ),
        (
            "E_ckpt_trunc",
            "CLEAR",
            eval_of(&p("mt_trunc"), &p("mug_set"), &p("mug"), "3", &p("e_tr"), &[]),
            Expect::Refused(&["mt_trunc", "tensors_sha256"]),
        ),
        (
            "E_no_modeljson",
            "CLEAR",
            eval_of(&p("mt_nojson"), &p("mug_set"), &p("mug"), "3", &p("e_nj"), &[]),
            Expect::Refused(&["mt_nojson", "model.json"]),
        ),
        (
            "E_model_is_data",
            "CLEAR",
            eval_of(&p("mug_set"), &p("mug_set"), &p("mug"), "2", &p("e_md"), &[]),
            Expect::Refused(&["mug_set", "model.json"]),
        ),
        (
            "E_arch_layers",
            "BT",
            eval_of(&p("mt_layers"), &p("mug_set"), &p("mug"), "3", &p("e_al"), &[]),
            Expect::Refused(&["l2"]),
        ),
        (
            "E_q1e12",
            "OK",
            eval_of(&p("mug_model"), &p("mug_set"), &p("mug"), big, &p("e_qbig"), &["--steps", "20"]),
            // The set's 5 held-out queries, and the table says so.
            Expect::Done(&["(n=5)"]),
        ),
    ];
    cases.extend(vec![
        (
            "GR_part_swapped",
            "SILENT",
            args(&[
                "grasps",
                "relabel",
                &swapped.display().to_string(),
                "--count",
                "20",
                "--out",
                &p("gr_ps"),
            ]),
            Expect::Refused(&["part_000.obj", "parts_sha256"]),
        ),
        (
            "GI_table_parquet",
            "UNCLEAR",
            args(&[
                "grasps",
                "import",
                &p("mug_grasps/grasps.parquet"),
                "--object",
                &p("mug"),
                "--out",
                &p("gi_table"),
            ]),
            Expect::Refused(&["grasps.parquet", "column \"object\"", "grasp table"]),
        ),
        (
            "GR_count1e12",
            "HANG",
            args(&["grasps", "relabel", &p("mug"), "--count", big, "--out", &p("gr_big")]),
            Expect::Refused(&["count", "more than 1000000"]),
        ),
        (
            "D_eval1e12",
            "HANG",
            args(&[
                "dataset",
                "build",
                "--object",
                &p("mug"),
                "--grasps",
                &p("mug_grasps"),
                "--out",
                &p("ds_ev"),
                "--queries",
                "2000",
                "--shard-rows",
                "1000",
                "--eval-queries",
                big,
                "--views",
                "2",
            ]),
            Expect::Refused(&["eval queries", "memory"]),
        ),
        (
            "D_q1e12",
            "HANG",
            args(&[
                "dataset",
                "build",
                "--object",
                &p("mug"),
                "--grasps",
                &p("mug_grasps"),
                "--out",
                &p("ds_q"),
                "--queries",
                big,
                "--eval-queries",
                "5",
                "--views",
                "2",
            ]),
            Expect::Refused(&["queries", "more than 1000000000", "GB"]),
        ),
        (
            "D_views1e6 (found since)",
            "HANG",
            args(&[
                "dataset",
                "build",
                "--object",
                &p("mug"),
                "--grasps",
                &p("mug_grasps"),
                "--out",
                &p("ds_views"),
                "--queries",
                "2000",
                "--eval-queries",
                "5",
                "--views",
                "1000000",
            ]),
            Expect::Refused(&["1000000 views", "at most"]),
        ),
        (
            "T_warmup_longer (found since)",
            "SILENT",
            train(&["--warmup-steps", "100000"], "t_warm"),
            Expect::Refused(&["warmup_steps", "100000", "never reach"]),
        ),
        (
            "T_hidden1e9",
            "HANG",
            train(&["--hidden", "1000000000"], "t_h"),
            Expect::Refused(&["network of", "memory"]),
        ),
        (
            "T_epsamples1e12",
            "HANG",
            train(&["--epoch-samples", big], "t_es"),
            Expect::Refused(&["epochs x epoch_samples", "1000000000000", "hours"]),
        ),
        (
            "T_same_data_twice",
            "UNCLEAR",
            args(&[
                "model",
                "train",
                "--data",
                &p("mug_set"),
                &p("mug_set"),
                "--out",
                &p("t_dd"),
                "--epochs",
                "1",
            ]),
            Expect::Refused(&["mug_set", "twice"]),
        ),
        (
            "E_q0",
            "UNCLEAR",
            eval_of(&p("mug_model"), &p("mug_set"), &p("mug"), "0", &p("eval_q0"), &[]),
            Expect::Refused(&["evaluation queries", "0 were asked for"]),
        ),
        (
            "RO_eval_fileout",
            "UNCLEAR",
            eval_of(&p("mug_model"), &p("mug_set"), &p("mug"), "3", &p("zerots.xml"), &[]),
            Expect::Refused(&["zerots.xml", "is a regular file, not a folder"]),
        ),
        (
            "T_swapped_shard_after_rebuild",
            "SILENT",
            args(&["model", "train", "--data", &p("set_swapped"), "--out", &p("t_sw1"), "--epochs", "1"]),
            Expect::Refused(&["queries_001.parquet"]),
        ),
        (
            "D_rebuild_swapped_shard",
            "LOST",
            build("set_swapped", &["--shard-rows", "1000", "--positives", "all"]),
            Expect::Refused(&["queries_001.parquet", "altered"]),
        ),
        (
            "D_rebuild_tampered_shard",
            "LOST",
            build("set_truncated", &["--shard-rows", "1000", "--positives", "all"]),
            Expect::Refused(&["queries_001.parquet", "altered"]),
        ),
        // The probe's read-only bind mount, without one: a folder under /proc cannot be made
        // (even by root), so each writer must stop at its output, naming it, before any work.
        (
            "RO_object_make",
            "CLEAR",
            args(&["object", "make", "--family", "mug", "--out", "/proc/ngdf-ro/mug"]),
            Expect::Refused(&["/proc/ngdf-ro/mug"]),
        ),
        (
            "RO_relabel",
            "CLEAR",
            args(&["grasps", "relabel", &p("mug"), "--count", "20", "--out", "/proc/ngdf-ro/gr"]),
            Expect::Refused(&["/proc/ngdf-ro/gr"]),
        ),
        (
            "RO_dataset",
            "CLEAR",
            args(&[
                "dataset",
                "build",
                "--object",
                &p("mug"),
                "--grasps",
                &p("mug_grasps"),
                "--out",
                "/proc/ngdf-ro/ds",
                "--queries",
                "2000",
            ]),
            Expect::Refused(&["/proc/ngdf-ro/ds"]),
        ),
        (
            "RO_train",
            "CLEAR",
            args(&["model", "train", "--data", &p("mug_set"), "--out", "/proc/ngdf-ro/m", "--epochs", "1"]),
            Expect::Refused(&["/proc/ngdf-ro/m"]),
        ),
        (
            "RO_eval",
            "UNCLEAR",
            eval_of(&p("mug_model"), &p("mug_set"), &p("mug"), "3", "/proc/ngdf-ro/e", &[]),
            Expect::Refused(&["creating the output folder /proc/ngdf-ro/e"]),
        ),
        (
            "RO_eval_rrd",
            "CLEAR",
            eval_of(
                &p("mug_model"),
                &p("mug_set"),
                &p("mug"),
                "3",
                &p("eval_rrd"),
                &["--rrd", "/proc/ngdf-ro/e.rrd"],
            ),
            Expect::Refused(&["/proc/ngdf-ro", "before the evaluation"]),
        ),
        (
            "RO_robot_rrd",
            "CLEAR",
            args(&["robot", "--rrd", "/proc/ngdf-ro/r.rrd"]),
            Expect::Refused(&["/proc/ngdf-ro"]),
        ),
        (
            "E_arch_mismatch",
            "BT",
            eval_of(&arch_model.display().to_string(), &p("mug_set"), &p("mug"), "3", &p("eval_arch"), &[]),
            Expect::Refused(&["shape"]),
        ),
        ("S_zerots", "SILENT", args(&["step", &p("zerots.xml")]), Expect::Refused(&["timestep"])),
        ("S_negts", "SILENT", args(&["step", &p("negts.xml")]), Expect::Refused(&["timestep"])),
        (
            "S_hugepos",
            "SILENT",
            args(&["step", &p("hugepos.xml")]),
            Expect::Refused(&["reset the state", "position"]),
        ),
        ("R_openNeg", "SILENT", args(&["robot", "--opening=-0.01"]), Expect::Refused(&["--opening", "0.04"])),
        ("R_openBig", "SILENT", args(&["robot", "--opening", "5"]), Expect::Refused(&["--opening"])),
        ("R_openNaN", "SILENT", args(&["robot", "--opening", "NaN"]), Expect::Refused(&["--opening"])),
        (
            "GI_g_noheader",
            "SILENT",
            args(&[
                "grasps",
                "import",
                &p("noheader.csv"),
                "--object",
                &p("mug"),
                "--frame",
                "ngdf",
                "--force",
                "--out",
                &p("gi"),
            ]),
            Expect::Done(&["3 "]),
        ),
        (
            "GR_rerun_other_count",
            "LOST",
            args(&["grasps", "relabel", &p("mug"), "--count", "30", "--out", &p("mug_grasps")]),
            Expect::Refused(&["mug_grasps", "other inputs"]),
        ),
        (
            "D_views0",
            "SILENT",
            args(&[
                "dataset",
                "build",
                "--object",
                &p("mug"),
                "--grasps",
                &p("mug_grasps"),
                "--out",
                &p("ds_v0"),
                "--queries",
                "2000",
                "--eval-queries",
                "5",
                "--views",
                "0",
            ]),
            Expect::Refused(&["views"]),
        ),
        ("T_lr0", "SILENT", train(&["--lr", "0"], "t_lr0"), Expect::Refused(&["lr", "0"])),
        ("T_lrneg", "SILENT", train(&["--lr=-0.001"], "t_lrneg"), Expect::Refused(&["lr", "-0.001"])),
        (
            "T_epsamples0",
            "SILENT",
            train(&["--epoch-samples", "0"], "t_es0"),
            Expect::Refused(&["epoch_samples"]),
        ),
        (
            "T_overwrite_no_resume",
            "LOST",
            train(&[], "mug_model"),
            Expect::Refused(&["holds a checkpoint", "--resume"]),
        ),
        (
            "T_resume_otherarch",
            "SILENT",
            train(&["--hidden", "64", "--resume"], "mug_model"),
            Expect::Refused(&["mug_model", "hidden"]),
        ),
        (
            "T_manifest_rows",
            "SILENT",
            args(&[
                "model",
                "train",
                "--data",
                &rows_set.display().to_string(),
                "--out",
                &p("t_rows"),
                "--epochs",
                "1",
                "--epoch-samples",
                "512",
                "--layers",
                "2",
                "--hidden",
                "32",
            ]),
            Expect::Refused(&["queries_000.parquet", "999999", "rows"]),
        ),
        ("E_steps0", "SILENT", eval(&["--steps", "0"]), Expect::Refused(&["steps"])),
        (
            "E_lrhuge",
            "SILENT",
            eval(&["--steps", "50", "--lr", "1e30"]),
            Expect::Refused(&["learning rate", "1e30"]),
        ),
        (
            "E_model_other_object",
            "SILENT",
            eval_of(&p("mug_model"), &p("bottle_set"), &p("bottle"), "3", &p("eval_other"), &[]),
            Expect::Refused(&["mug_0", "bottle_0"]),
        ),
        (
            "OR_points0",
            "SILENT",
            args(&["object", "render", &p("mug"), "--points", "0"]),
            Expect::Refused(&["--points 0"]),
        ),
        (
            "OR_noiseNeg",
            "SILENT",
            args(&["object", "render", &p("mug"), "--points", "200", "--noise=-1"]),
            Expect::Refused(&["noise", "-1"]),
        ),
        (
            "OR_noiseHuge",
            "SILENT",
            args(&["object", "render", &p("mug"), "--points", "200", "--noise", "1000"]),
            Expect::Refused(&["noise", "1000"]),
        ),
    ]);
    run_table(&cases);
    // The headerless file's three rows are three grasps (the probe saw its first eaten as a
    // header); the grasps the refused rerun would have replaced are untouched.
    use ngdf::io::Artifact;
    assert_eq!(ngdf::grasps::GraspTable::load(dir.join("gi")).unwrap().records.len(), 3);
    assert_eq!(ngdf::grasps::GraspTable::load(dir.join("mug_grasps")).unwrap().records.len(), 40);
    // The files the refused outputs would have replaced are untouched.
    assert!(std::fs::read_to_string(dir.join("zerots.xml")).unwrap().starts_with("<mujoco>"));
    assert!(std::fs::read_to_string(dir.join("negts.xml")).unwrap().starts_with("<mujoco>"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs every case; prints the verdict table; fails naming each case that regressed.
fn run_table(cases: &[(&str, &str, Vec<String>, Expect)]) {
    let mut failures = Vec::new();
    let mut verdicts = String::from("| case | probe's verdict | now |\n|---|---|---|\n");
    for (id, before, args, expect) in cases {
        let (ok, text) = ngdf(args);
        assert!(!text.contains("stack backtrace"), "{id} printed a backtrace: {text}");
        let first = text.lines().find(|l| l.starts_with("error")).unwrap_or("").to_string();
        let (pass, now) = match expect {
            Expect::Refused(frags) => {
                (!ok && frags.iter().all(|f| text.contains(f)), format!("refused: {first}"))
            }
            Expect::Done(frags) => (ok && frags.iter().all(|f| text.contains(f)), "done".to_string()),
        };
        assert!(!text.contains("panicked"), "{id} panicked: {text}");
        verdicts
            .push_str(&format!("| {id} | {before} | {} |\n", if pass { now } else { "REGRESSED".into() }));
        if !pass {
            failures.push(format!(
                "{id}: ngdf {}\n  exit ok: {ok}\n  {}",
                args.join(" "),
                text.replace('\n', "\n  ")
            ));
        }
    }
    println!("{verdicts}");
    assert!(failures.is_empty(), "{} of {} cases:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

/// A closed box of side `a` (m), offset by `at`, as OBJ faces from index `base` + 1.
fn box_obj(a: f64, at: [f64; 3], base: usize) -> String {
    let mut s = String::new();
    for i in 0..8 {
        let v = [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64];
        s.push_str(&format!("v {} {} {}\n", at[0] + a * v[0], at[1] + a * v[1], at[2] + a * v[2]));
    }
    // Outward triangles of the unit cube's six faces (corner i = x + 2y + 4z).
    for t in [
        [0, 2, 3],
        [0, 3, 1],
        [4, 5, 7],
        [4, 7, 6],
        [0, 1, 5],
        [0, 5, 4],
        [2, 6, 7],
        [2, 7, 3],
        [0, 4, 6],
        [0, 6, 2],
        [1, 3, 7],
        [1, 7, 5],
    ] {
        s.push_str(&format!("f {} {} {}\n", base + t[0] + 1, base + t[1] + 1, base + t[2] + 1));
    }
    s
}

#[test]
fn every_malformed_mesh_the_probe_tried_is_refused_with_its_fault_and_every_valid_one_imported() {
    let dir = std::env::temp_dir().join(format!("ngdf-probe-mesh-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("adir.obj")).unwrap();
    let write = |name: &str, bytes: &[u8]| std::fs::write(dir.join(name), bytes).unwrap();
    let cube = box_obj(0.05, [0.0; 3], 0);
    write("box.obj", cube.as_bytes());
    write("box.txt", cube.as_bytes());
    write("ünïcödé 目录.obj", cube.as_bytes());
    write("empty.obj", b"");
    write("empty.stl", b"");
    write(
        "garbage.stl",
        &(0..4096u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect::<Vec<_>>(),
    );
    let mut big = vec![0u8; 80];
    big.extend_from_slice(&u32::MAX.to_le_bytes());
    write("stl_bigcount.stl", &big);
    write(
        "ascii_bad.stl",
        b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 zero\nendloop\nendfacet\nendsolid x\n",
    );
    write("garbage.obj", &[0xff, 0xfe, 0x00, 0x41]);
    write("nan.obj", b"v 0 0 NaN\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    write("huge.obj", b"v 0 1e300 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    write("huge30.obj", box_obj(1e30, [0.0; 3], 0).as_bytes());
    write("tri.obj", b"v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 1 2 3\n");
    write("badidx.obj", b"v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 1 2 9\n");
    write("idx0.obj", b"v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 0 1 2\n");
    write("twovert.obj", b"v 0 0 0\nv 0.05 0 0\nf 1 2\n");
    let open: String =
        cube.lines().filter(|l| l != &"f 1 3 4" && l != &"f 1 4 2").map(|l| format!("{l}\n")).collect();
    write("openbox.obj", open.as_bytes());
    let inverted: String = cube
        .lines()
        .map(|l| match l.strip_prefix("f ") {
            Some(f) => {
                let v: Vec<&str> = f.split(' ').collect();
                format!("f {} {} {}\n", v[0], v[2], v[1])
            }
            None => format!("{l}\n"),
        })
        .collect();
    write("inverted.obj", inverted.as_bytes());
    write("box200m.obj", box_obj(200.0, [0.0; 3], 0).as_bytes());
    write("box0p1mm.obj", box_obj(1e-4, [0.0; 3], 0).as_bytes());
    write(
        "twoboxes.obj",
        [box_obj(0.05, [0.0; 3], 0), box_obj(0.05, [0.2, 0.0, 0.0], 8)].concat().as_bytes(),
    );
    write(
        "negidx.obj",
        b"v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nf -4 -2 -3\nf -4 -3 -1\nf -4 -1 -2\nf -3 -2 -1\n",
    );
    // The second probe's classes: inputs that are not regular files, a binary STL whose header
    // disagrees with its length (2 facets claimed, the cube's 12 held).
    assert!(Command::new("mkfifo").arg(dir.join("pipe.stl")).status().unwrap().success());
    std::os::unix::fs::symlink("/dev/zero", dir.join("zero.stl")).unwrap();
    let cube_mesh = ngdf::objects::import::read_mesh_file(dir.join("box.obj")).unwrap();
    let mut short = ngdf::objects::import::to_stl(&cube_mesh).unwrap();
    assert_eq!(short.len(), 84 + 50 * 12);
    short[80..84].copy_from_slice(&2u32.to_le_bytes());
    write("header2.stl", &short);
    let p = |name: &str| dir.join(name).display().to_string();
    let import = |file: &str, extra: &[&str], out: &str| -> Vec<String> {
        let mut a: Vec<String> = vec!["object".into(), "import".into(), p(file)];
        a.extend(extra.iter().map(|s| s.to_string()));
        a.extend(["--out".to_string(), p(out)]);
        a
    };
    let refused = |file: &str, frags: &'static [&'static str]| {
        (import(file, &[], &format!("out_{file}")), Expect::Refused(frags))
    };
    let cases: Vec<(&str, &str, Vec<String>, Expect)> = [
        ("M00_box_ok", "REF", (import("box.obj", &[], "box"), Expect::Done(&["box:"]))),
        ("M_empty_obj", "CLEAR", refused("empty.obj", &["empty.obj", "no triangles"])),
        ("M_empty_stl", "CLEAR", refused("empty.stl", &["empty.stl", "not a readable STL file"])),
        ("M_garbage_stl", "CLEAR", refused("garbage.stl", &["garbage.stl", "not a readable STL file"])),
        (
            "M_stl_bigcount",
            "CLEAR",
            refused("stl_bigcount.stl", &["stl_bigcount.stl", "not a readable STL file"]),
        ),
        ("M_ascii_bad_stl", "CLEAR", refused("ascii_bad.stl", &["ascii_bad.stl", "STL"])),
        ("M_garbage_obj", "CLEAR", refused("garbage.obj", &["garbage.obj", "UTF-8"])),
        ("M_nan_obj", "CLEAR", refused("nan.obj", &["nan.obj", "non-finite"])),
        ("M_huge_obj", "CLEAR", refused("huge.obj", &["huge.obj", "non-finite"])),
        ("M_huge30", "CLEAR", refused("huge30.obj", &["huge30.obj", "m across"])),
        ("M_tri_obj", "CLEAR", refused("tri.obj", &["tri.obj", "not watertight"])),
        ("M_badidx_obj", "CLEAR", refused("badidx.obj", &["badidx.obj", "index"])),
        ("M_idx0", "CLEAR", refused("idx0.obj", &["idx0.obj", "index"])),
        ("M_twovertface", "CLEAR", refused("twovert.obj", &["twovert.obj", "no triangles"])),
        ("M_openbox_obj", "CLEAR", refused("openbox.obj", &["openbox.obj", "not watertight"])),
        (
            "M_inverted_obj",
            "OK",
            (import("inverted.obj", &[], "inverted"), Expect::Done(&["\"flipped\":true"])),
        ),
        ("M_box200m", "CLEAR", refused("box200m.obj", &["box200m.obj", "200.0000 m across"])),
        ("M_box0p1mm", "CLEAR", refused("box0p1mm.obj", &["box0p1mm.obj", "0.0001 m across"])),
        ("M2_fifo", "RUNAWAY", refused("pipe.stl", &["pipe.stl", "a FIFO, not a regular file"])),
        ("M2_dev_zero", "RUNAWAY", refused("zero.stl", &["zero.stl", "character device"])),
        ("M2_stl_header", "UNCLEAR", refused("header2.stl", &["header2.stl", "says 2 facets", "684 bytes"])),
        (
            "M2_import_over_another",
            "LOST",
            (
                import("twoboxes.obj", &[], "box"),
                Expect::Refused(&["box", "holds object box already", "--replace"]),
            ),
        ),
        (
            "M2_import_replace",
            "LOST",
            (import("twoboxes.obj", &["--replace"], "box"), Expect::Done(&["twoboxes: 24 triangles"])),
        ),
        ("M_negidx_tetra", "OK", (import("negidx.obj", &[], "neg"), Expect::Done(&["negidx: 4 triangles"]))),
        ("M_twoboxes", "OK", (import("twoboxes.obj", &[], "two"), Expect::Done(&["twoboxes: 24 triangles"]))),
        ("M_dir", "CLEAR", refused("adir.obj", &["adir.obj", "directory"])),
        ("M_missing", "CLEAR", refused("nope.obj", &["nope.obj", "No such file"])),
        ("M_unicode", "OK", (import("ünïcödé 目录.obj", &[], "ü 目录"), Expect::Done(&["wrote"]))),
        ("M_txt", "CLEAR", refused("box.txt", &["box.txt", ".obj or .stl"])),
        (
            "M_scale0",
            "CLEAR",
            (import("box.obj", &["--scale", "0"], "s0"), Expect::Refused(&["box.obj", "scale 0"])),
        ),
        (
            "M_scaleNaN",
            "CLEAR",
            (import("box.obj", &["--scale", "NaN"], "snan"), Expect::Refused(&["scale NaN"])),
        ),
        (
            "M_scaleInf",
            "CLEAR",
            (import("box.obj", &["--scale", "inf"], "sinf"), Expect::Refused(&["scale inf"])),
        ),
        (
            "M2_scale_overflow",
            "UNCLEAR",
            (
                import("box.obj", &["--scale", "1e300"], "s300"),
                Expect::Refused(&["box.obj", "scale", "1e300 is not in"]),
            ),
        ),
        (
            "M2_scale_underflow",
            "UNCLEAR",
            (
                import("box.obj", &["--scale", "1e-300"], "sm300"),
                Expect::Refused(&["box.obj", "scale", "1e-300 is not in"]),
            ),
        ),
        ("M_scaleNeg", "CLEAR", (import("box.obj", &["--scale", "-1"], "sneg"), Expect::Refused(&["-1"]))),
        (
            "M_scaleNeg2",
            "CLEAR",
            (import("box.obj", &["--scale=-1"], "sneg2"), Expect::Refused(&["scale -1"])),
        ),
    ]
    .into_iter()
    .map(|(id, before, (args, expect))| (id, before, args, expect))
    .collect();
    run_table(&cases);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_bad_scene_configuration_and_path_the_probe_tried_for_step_info_and_robot_is_refused_by_name() {
    let dir = std::env::temp_dir().join(format!("ngdf-probe-sim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("adir")).unwrap();
    let write = |name: &str, text: &str| std::fs::write(dir.join(name), text).unwrap();
    let body = "<worldbody><body pos=\"0 0 1\"><freejoint/><geom size=\"0.05\"/></body></worldbody>";
    write("ok.xml", &format!("<mujoco>{body}</mujoco>"));
    write("malformed.xml", "<mujoco>\n<worldbody>\n</mujoco>\n");
    write("unknownattr.xml", &format!("<mujoco><option bogus=\"1\"/>{body}</mujoco>"));
    write("missinginclude.xml", "<mujoco>\n<include file=\"does_not_exist.xml\"/>\n</mujoco>\n");
    write("empty.xml", "");
    write("garbage.obj", "\u{1}\u{2}not xml at all");
    write(
        "nanpos.xml",
        "<mujoco><worldbody><body pos=\"0 0 NaN\"><freejoint/><geom size=\"0.05\"/></body></worldbody></mujoco>",
    );
    let p = |name: &str| dir.join(name).display().to_string();
    let args = |a: &[&str]| -> Vec<String> { a.iter().map(|s| s.to_string()).collect() };
    let step = |file: &str, frags: &'static [&'static str]| {
        (args(&["step", &p(file), "--steps", "200"]), Expect::Refused(frags))
    };
    let robot = |q: &str, frags: &'static [&'static str]| {
        (args(&["robot", &format!("--q={q}")]), Expect::Refused(frags))
    };
    let cases: Vec<(&str, &str, Vec<String>, Expect)> = [
        ("S_ok", "REF", (args(&["step", &p("ok.xml"), "--steps", "200"]), Expect::Done(&["200 steps"]))),
        (
            "S3_steps_huge (fresh)",
            "RUNAWAY",
            (
                args(&["step", &p("ok.xml"), "--steps", "1000000000000"]),
                Expect::Refused(&["steps", "0..=10000000"]),
            ),
        ),
        ("S_malformed", "CLEAR", step("malformed.xml", &["malformed.xml", "could not load MJCF"])),
        ("S_unknownattr", "CLEAR", step("unknownattr.xml", &["unknownattr.xml", "bogus"])),
        (
            "S_missinginclude",
            "CLEAR",
            step("missinginclude.xml", &["missinginclude.xml", "does_not_exist.xml"]),
        ),
        ("S_empty", "CLEAR", step("empty.xml", &["empty.xml", "empty"])),
        ("S_garbage", "CLEAR", step("garbage.obj", &["garbage.obj", "could not load MJCF"])),
        ("S_dir", "CLEAR", (args(&["step", &p("adir")]), Expect::Refused(&["adir", "not a file"]))),
        ("S_nanpos", "CLEAR", step("nanpos.xml", &["nanpos.xml"])),
        ("S_steps0", "OK", (args(&["step", &p("ok.xml"), "--steps", "0"]), Expect::Done(&["0 steps"]))),
        ("I_steps0", "CLEAR", (args(&["info", "--steps", "0"]), Expect::Refused(&["self-test", "0 steps"]))),
        ("R_ok", "REF", (args(&["robot"]), Expect::Done(&["tcp"]))),
        ("R_q6", "CLEAR", robot("0,0,0,0,0,0", &["6 values", "7 joints"])),
        ("R_q8", "CLEAR", robot("0,0,0,-1.5,0,1.5,0.7,0", &["8 values", "7 joints"])),
        ("R_qNaN", "CLEAR", robot("0,NaN,0,-1.5,0,1.5,0.7", &["joint2", "not finite"])),
        ("R_qInf", "CLEAR", robot("0,inf,0,-1.5,0,1.5,0.7", &["joint2", "not finite"])),
        ("R_qOOL", "CLEAR", robot("0,0,0,5,0,1.5,0.7", &["joint4", "limits"])),
        ("R_qletters", "CLEAR", robot("a,b,c,d,e,f,g", &["'a'", "--q"])),
        ("R_qempty", "CLEAR", robot("", &["--q"])),
        ("R_qspaces", "CLEAR", robot("0, 0, 0, -1.5, 0, 1.5, 0.7", &["' 0'", "--q"])),
        (
            "R_openNaN_rrd",
            "CLEAR",
            (args(&["robot", "--opening", "NaN", "--rrd", &p("r.rrd")]), Expect::Refused(&["--opening"])),
        ),
        (
            "R_rrd_isdir",
            "CLEAR",
            (args(&["robot", "--rrd", &p("adir")]), Expect::Refused(&["adir", "directory"])),
        ),
        (
            "R_urdf_isdir",
            "CLEAR",
            (args(&["robot", "--export-urdf", &p("adir")]), Expect::Refused(&["adir", "directory"])),
        ),
    ]
    .into_iter()
    .map(|(id, before, (args, expect))| (id, before, args, expect))
    .collect();
    run_table(&cases);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_bad_grasp_file_the_probe_tried_is_refused_with_its_row_column_or_fault() {
    let dir = std::env::temp_dir().join(format!("ngdf-probe-gi-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let p = |name: &str| dir.join(name).display().to_string();
    must(&["object", "make", "--family", "mug", "--seed", "0", "--out", &p("mug")]);
    let header = (0..16).map(|k| format!("m{}{}", k / 4, k % 4)).collect::<Vec<_>>().join(",") + "\n";
    let row = |m: [f64; 16]| m.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",") + "\n";
    let ok = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.3, 0.0, 0.0, 0.0, 1.0];
    let with = |k: usize, v: f64| {
        let mut m = ok;
        m[k] = v;
        m
    };
    let rows = |extra: &str| format!("{header}{}{}{extra}", row(ok), row(ok));
    let write = |name: &str, bytes: &[u8]| std::fs::write(dir.join(name), bytes).unwrap();
    write("g_ok.csv", rows("").as_bytes());
    write("g_15.csv", "1,0,0,0,0,1,0,0,0,0,1,0.3,0,0,0\n".as_bytes());
    write("g_17.csv", "1,0,0,0,0,1,0,0,0,0,1,0.3,0,0,0,1,7\n".as_bytes());
    write("g_semicolon.csv", rows("").replace(',', ";").as_bytes());
    let scaled = [2.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.3, 0.0, 0.0, 0.0, 1.0];
    write("g_scaled.csv", format!("{header}{}", row(scaled)).as_bytes());
    write("g_reflect.csv", format!("{header}{}", row(with(10, -1.0))).as_bytes());
    write("g_bottomrow.csv", format!("{header}{}", row(with(14, 1.0))).as_bytes());
    write("g_nan.csv", rows(&row(with(3, f64::NAN))).as_bytes());
    write("g_string.csv", rows("abc,0,0,0,0,1,0,0,0,0,1,0.3,0,0,0,1\n").as_bytes());
    write("g_overflow.csv", format!("{header}1e400,0,0,0,0,1,0,0,0,0,1,0.3,0,0,0,1\n").as_bytes());
    write("g_ragged.csv", rows("1,0,0,0,0,1,0,0,0,0,1,0.3,0,0,0\n").as_bytes());
    write("g_headeronly.csv", header.as_bytes());
    write("g_empty.csv", b"");
    write("g_bom.csv", format!("\u{feff}{}", rows("")).as_bytes());
    write("trunc.parquet", b"PAR1\x00\x01\x02");
    write("g_csv_as.parquet", rows("").as_bytes());
    let import = |file: &str, extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> =
            ["grasps", "import", &p(file), "--object", &p("mug"), "--frame", "ngdf", "--force"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a.extend(["--out".to_string(), p(&format!("out_{file}_{}", extra.join("_")))]);
        a
    };
    let refused = |file: &str, frags: &'static [&'static str]| (import(file, &[]), Expect::Refused(frags));
    let mut noobject = import("g_ok.csv", &[]);
    noobject[4] = p("nonexist");
    let cases: Vec<(&str, &str, Vec<String>, Expect)> = [
        ("G_ok", "REF", (import("g_ok.csv", &[]), Expect::Done(&["2 "]))),
        ("GI_g_15", "CLEAR", refused("g_15.csv", &["g_15.csv", "15 columns", "16"])),
        ("GI_g_17", "CLEAR", refused("g_17.csv", &["g_17.csv", "17 columns"])),
        ("GI_semicolon", "CLEAR", refused("g_semicolon.csv", &["g_semicolon.csv", "1 columns"])),
        ("GI_g_scaled", "CLEAR", refused("g_scaled.csv", &["g_scaled.csv", "row 1", "not a rotation"])),
        ("GI_g_reflect", "CLEAR", refused("g_reflect.csv", &["g_reflect.csv", "row 1", "not a rotation"])),
        ("GI_g_bottomrow", "CLEAR", refused("g_bottomrow.csv", &["g_bottomrow.csv", "last row"])),
        ("GI_g_nan", "CLEAR", refused("g_nan.csv", &["g_nan.csv", "row 3 column 4", "not a finite number"])),
        ("GI_g_string", "CLEAR", refused("g_string.csv", &["g_string.csv", "column"])),
        (
            "GI_overflow",
            "CLEAR",
            refused("g_overflow.csv", &["g_overflow.csv", "row 1 column 1", "not a finite number"]),
        ),
        ("GI_g_ragged", "CLEAR", refused("g_ragged.csv", &["g_ragged.csv", "row 3"])),
        ("GI_g_headeronly", "CLEAR", refused("g_headeronly.csv", &["g_headeronly.csv", "no grasps"])),
        ("GI_g_empty", "CLEAR", refused("g_empty.csv", &["g_empty.csv"])),
        ("GI_bom", "OK", (import("g_bom.csv", &[]), Expect::Done(&["2 "]))),
        ("GI_trunc_parquet", "CLEAR", refused("trunc.parquet", &["trunc.parquet", "Parquet"])),
        ("GI_csv_as_parquet", "CLEAR", refused("g_csv_as.parquet", &["g_csv_as.parquet", "Parquet"])),
        ("GI_noobject", "CLEAR", (noobject, Expect::Refused(&["nonexist", "manifest.json"]))),
        (
            "GI_threads0",
            "CLEAR",
            (import("g_ok.csv", &["--threads", "0"]), Expect::Refused(&["threads", "at least 1"])),
        ),
        (
            "GI_chunk0",
            "CLEAR",
            (import("g_ok.csv", &["--chunk", "0"]), Expect::Refused(&["chunk", "at least 1"])),
        ),
    ]
    .into_iter()
    .map(|(id, before, (args, expect))| (id, before, args, expect))
    .collect();
    run_table(&cases);
    let _ = std::fs::remove_dir_all(&dir);
}

/// An edit of a file by its name and bytes: the new bytes, or `None` to leave it out.
type FileEdit<'a> = &'a dyn Fn(&str, Vec<u8>) -> Option<Vec<u8>>;

/// A copy of the files of folder `from` as `to`, with `edit` applied to each.
fn copy_folder(from: &Path, to: &Path, edit: FileEdit<'_>) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if e.path().is_file()
            && let Some(bytes) = edit(&name, std::fs::read(e.path()).unwrap())
        {
            std::fs::write(to.join(&name), bytes).unwrap();
        }
    }
}

/// An edit that replaces the first `from` in file `file` by `to` and keeps every other file.
fn replace_in(
    file: &'static str,
    from: &'static str,
    to: &'static str,
) -> impl Fn(&str, Vec<u8>) -> Option<Vec<u8>> {
    move |name, b| {
        Some(if name == file { String::from_utf8(b).unwrap().replacen(from, to, 1).into_bytes() } else { b })
    }
}

#[test]
fn every_bad_relabelling_the_probe_tried_is_refused_by_name_and_the_good_ones_run() {
    let dir = std::env::temp_dir().join(format!("ngdf-probe-gr-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let p = |name: &str| dir.join(name).display().to_string();
    must(&["object", "make", "--family", "mug", "--seed", "0", "--out", &p("mug")]);
    let mug = dir.join("mug");
    copy_folder(&mug, &dir.join("mesh_edited"), &replace_in("mesh.obj", "v ", "v 0.001"));
    copy_folder(&mug, &dir.join("part_missing"), &|name, b| (name != "part_010.obj").then_some(b));
    copy_folder(&mug, &dir.join("part_garbage"), &|name, b| {
        Some(if name == "part_010.obj" { vec![0x76, 0x20, 0xff, 0xfe] } else { b })
    });
    copy_folder(
        &mug,
        &dir.join("mass_negative"),
        &replace_in("manifest.json", "\"mass_kg\": 0.5", "\"mass_kg\": -0.5"),
    );
    copy_folder(
        &mug,
        &dir.join("friction_nan"),
        &replace_in("manifest.json", "\"friction\": 0.9", "\"friction\": NaN"),
    );
    copy_folder(
        &mug,
        &dir.join("friction_negative"),
        &replace_in("manifest.json", "\"friction\": 0.9", "\"friction\": -3"),
    );
    let relabel = |asset: &str, extra: &[&str], out: &str| -> Vec<String> {
        let mut a: Vec<String> = vec!["grasps".into(), "relabel".into(), p(asset)];
        a.extend(extra.iter().map(|s| s.to_string()));
        a.extend(["--out".to_string(), p(out)]);
        a
    };
    let refused = |asset: &str, frags: &'static [&'static str]| {
        (relabel(asset, &["--count", "20"], &format!("out_{asset}")), Expect::Refused(frags))
    };
    let cases: Vec<(&str, &str, Vec<String>, Expect)> = [
        (
            "GR_count0",
            "CLEAR",
            (relabel("mug", &["--count", "0"], "gr0"), Expect::Refused(&["count", "at least 1"])),
        ),
        ("GR_count5", "OK", (relabel("mug", &["--count", "5"], "gr5"), Expect::Done(&["5 "]))),
        (
            "GR_seedmax",
            "OK",
            (
                relabel("mug", &["--count", "5", "--seed", "18446744073709551615"], "grseed"),
                Expect::Done(&["5 "]),
            ),
        ),
        (
            "GR_seedover",
            "CLEAR",
            (
                relabel("mug", &["--count", "5", "--seed", "18446744073709551616"], "grseed2"),
                Expect::Refused(&["--seed", "too large"]),
            ),
        ),
        (
            "GR_countneg",
            "CLEAR",
            (relabel("mug", &["--count=-5"], "grneg"), Expect::Refused(&["--count", "-5"])),
        ),
        (
            "GR_threads0",
            "CLEAR",
            (relabel("mug", &["--count", "5", "--threads", "0"], "grt0"), Expect::Refused(&["threads"])),
        ),
        (
            "GR2_threads_huge",
            "RUNAWAY",
            (
                relabel("mug", &["--count", "5", "--threads", "1000000000"], "grth"),
                Expect::Refused(&["threads", "1000000000", "four per core"]),
            ),
        ),
        (
            "GR2_out_is_a_file",
            "UNCLEAR",
            (
                relabel("mug", &["--count", "5"], "mug/manifest.json"),
                Expect::Refused(&["manifest.json", "is a regular file, not a folder"]),
            ),
        ),
        (
            "GR2_trial_lag_huge",
            "SILENT",
            (
                relabel("mug", &["--count", "5", "--trial", r#"{"hand_lag_s": 1e308}"#], "grlag"),
                Expect::Refused(&["hand_lag_s", "1e308", "0.1 s"]),
            ),
        ),
        (
            "GR_chunk1",
            "OK",
            (relabel("mug", &["--count", "5", "--chunk", "1"], "grc1"), Expect::Done(&["5 "])),
        ),
        ("GR_mesh_edited", "CLEAR", refused("mesh_edited", &["mesh_edited", "mesh.obj", "mesh_sha256"])),
        ("GR_part_missing", "CLEAR", refused("part_missing", &["part_010.obj"])),
        ("GR_part_garbage", "CLEAR", refused("part_garbage", &["part_010.obj"])),
        ("GR_mass_negative", "CLEAR", refused("mass_negative", &["mass", "-0.5"])),
        ("GR_friction_NaN_json", "CLEAR", refused("friction_nan", &["friction_nan", "manifest.json"])),
        ("GR_friction_neg", "CLEAR", refused("friction_negative", &["friction", "-3"])),
    ]
    .into_iter()
    .map(|(id, before, (args, expect))| (id, before, args, expect))
    .collect();
    run_table(&cases);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The config fuzz target's body on stable Rust: every committed config and the fuzz seeds,
/// each mutated many ways (values swapped for extreme ones, lines dropped or doubled, the text
/// cut, a huge value), through every config reader. None may panic; every error stays short.
#[test]
fn every_config_reader_answers_mutated_configs_with_a_value_or_a_short_error() {
    use rand::{Rng, SeedableRng};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut texts: Vec<(String, String)> = Vec::new();
    let mut folders = vec![root.join("experiments/configs")];
    while let Some(dir) = folders.pop() {
        for entry in std::fs::read_dir(&dir).unwrap().flatten() {
            let path = entry.path();
            if path.is_dir() {
                folders.push(path);
            } else if path.extension().is_some_and(|e| e == "toml") {
                texts.push((path.display().to_string(), std::fs::read_to_string(&path).unwrap()));
            }
        }
    }
    for entry in std::fs::read_dir(root.join("fuzz/seeds/configs")).unwrap().flatten() {
        let bytes = std::fs::read(entry.path()).unwrap();
        texts.push((entry.path().display().to_string(), String::from_utf8_lossy(&bytes[1..]).into_owned()));
    }
    texts.sort();
    assert!(texts.len() >= 10, "{} configs found", texts.len());
    let extremes = [
        "0",
        "-1",
        "1e308",
        "-1e308",
        "nan",
        "inf",
        "-inf",
        "18446744073709551616",
        "1000000000000",
        "1e-308",
        "\"x\"",
        "[]",
        "{}",
        "true",
        "0.0",
        "-0.0",
        "4294967297",
    ];
    let huge = format!("\"{}\"", "9".repeat(200_000));
    // A recorded seed: the same mutations every run.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(40);
    let (mut tried, mut refused) = (0, 0);
    for (name, text) in &texts {
        for m in 0..60 {
            let lines: Vec<&str> = text.lines().collect();
            let k = rng.random_range(0..lines.len().max(1));
            let mutated = match m % 5 {
                // A value swapped for an extreme one.
                0 | 1 => {
                    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
                    if let Some(line) = out.get_mut(k)
                        && let Some((key, _)) = line.split_once('=')
                    {
                        *line = format!("{key}= {}", extremes[rng.random_range(0..extremes.len())]);
                    }
                    out.join("\n")
                }
                2 => lines
                    .iter()
                    .enumerate()
                    .filter(|&(i, _)| i != k)
                    .map(|(_, l)| *l)
                    .collect::<Vec<_>>()
                    .join("\n"),
                3 => {
                    let cut = rng.random_range(0..=text.len());
                    let cut = (0..=cut).rev().find(|&c| text.is_char_boundary(c)).unwrap_or(0);
                    text[..cut].to_string()
                }
                _ => {
                    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
                    if let Some(line) = out.get_mut(k)
                        && let Some((key, _)) = line.split_once('=')
                    {
                        *line = format!("{key}= {huge}");
                    }
                    out.join("\n")
                }
            };
            for which in 0..ngdf::fuzzing::CONFIG_READERS {
                tried += 1;
                let answer = std::panic::catch_unwind(|| ngdf::fuzzing::config_reader(which, &mutated));
                let Ok(answer) = answer else {
                    panic!("reader {which} panicked on mutation {m} of {name}:\n{mutated}");
                };
                if let Err(e) = answer {
                    refused += 1;
                    let len = e.to_string().len();
                    let cap = ngdf::fuzzing::config_error_cap(mutated.len());
                    assert!(len <= cap, "reader {which}, mutation {m} of {name}: an error of {len} bytes");
                }
            }
        }
    }
    // Each config is for one reader: most inputs are refused, and so the errors were seen.
    assert!(tried >= 3000 && refused > tried / 2, "{refused} of {tried} inputs refused");
    eprintln!("{refused} of {tried} mutated configs refused, none panicked");
}
