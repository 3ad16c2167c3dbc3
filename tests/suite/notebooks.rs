//! The notebooks' code, compiled and run: notebooks/pipeline.ipynb's cells (extracted by
//! build.rs) must keep working against the library.

#[test]
fn pipeline_notebook_cells_compile_and_run() {
    include!(concat!(env!("OUT_DIR"), "/notebook_pipeline.rs"));
}
