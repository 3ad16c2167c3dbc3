//! The notebooks' code, compiled and run: the cells of notebooks/pipeline.ipynb,
//! notebooks/planning.ipynb and notebooks/shape_conditioning.ipynb (extracted by build.rs) must keep working against the library.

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
