//! The notebooks' code, compiled and run: the cells of every notebook (extracted by build.rs)
//! must keep working against the library; and every committed notebook carries the outputs of a
//! whole run (`scripts/notebook.sh`), none of them an error.

/// The notebooks build.rs extracts and scripts/notebook.sh executes.
const NOTEBOOKS: [&str; 4] = ["pipeline", "planning", "shape_conditioning", "realworld"];

#[test]
fn every_committed_notebook_has_the_outputs_of_a_whole_run() {
    let mut listed: Vec<String> = std::fs::read_dir("notebooks")
        .unwrap()
        .filter_map(|e| e.unwrap().file_name().into_string().ok())
        .filter_map(|n| n.strip_suffix(".ipynb").map(str::to_string))
        .filter(|n| !n.starts_with('.'))
        .collect();
    listed.sort();
    let mut expected: Vec<String> = NOTEBOOKS.iter().map(|n| n.to_string()).collect();
    expected.sort();
    assert_eq!(listed, expected, "notebooks/ and the notebooks the suite runs differ (build.rs, NOTEBOOKS)");
    for name in NOTEBOOKS {
        let path = format!("notebooks/{name}.ipynb");
        let nb: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let mut last = 0;
        for (i, cell) in
            nb["cells"].as_array().unwrap().iter().enumerate().filter(|(_, c)| c["cell_type"] == "code")
        {
            let source: String = match &cell["source"] {
                serde_json::Value::Array(lines) => lines.iter().filter_map(|l| l.as_str()).collect(),
                serde_json::Value::String(s) => s.clone(),
                _ => String::new(),
            };
            let count = cell["execution_count"].as_u64();
            assert!(
                count.is_some_and(|c| c > last),
                "{path}: code cell {i} was not run after the one before it"
            );
            last = count.unwrap();
            let outputs = cell["outputs"].as_array().unwrap();
            for o in outputs {
                assert_ne!(
                    o["output_type"], "error",
                    "{path}: code cell {i} saved an error: {}",
                    o["evalue"]
                );
                let text =
                    o["text"].as_array().map(|t| t.iter().filter_map(|l| l.as_str()).collect::<String>());
                assert!(
                    !text.unwrap_or_default().contains("panicked"),
                    "{path}: code cell {i} saved a panic"
                );
            }
            // Cells of evcxr's commands only (`:dep`, `:opt`) print nothing; every other one
            // shows something.
            let commands_only =
                source.lines().all(|l| l.trim().is_empty() || l.trim_start().starts_with(':'));
            assert!(
                commands_only || !outputs.is_empty(),
                "{path}: code cell {i} has no output: run scripts/notebook.sh {name}"
            );
        }
    }
}

#[test]
fn pipeline_notebook_cells_compile_and_run() {
    include!(concat!(env!("OUT_DIR"), "/notebook_pipeline.rs"));
}

#[test]
fn planning_notebook_cells_compile_and_run() {
    include!(concat!(env!("OUT_DIR"), "/notebook_planning.rs"));
}

#[test]
fn shape_conditioning_notebook_cells_compile_and_run() {
    include!(concat!(env!("OUT_DIR"), "/notebook_shape_conditioning.rs"));
}

#[test]
fn realworld_notebook_cells_compile_and_run() {
    include!(concat!(env!("OUT_DIR"), "/notebook_realworld.rs"));
}
