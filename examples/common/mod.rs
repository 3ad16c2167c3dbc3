//! What the table-trial diagnostics (`hand_inside`, `grasp_contacts`) share: their first five
//! arguments and the protocol as `realworld_best.toml` runs the centred grasp.

use ngdf::eval::reach::Sensing;
use ngdf::eval::realworld::RealWorldOptions;
use ngdf::io::Artifact;
use ngdf::model::FieldModel;
use ngdf::objects::asset::ObjectAsset;
use ngdf::sim::table::StableClass;

/// OBJECT MODEL TRIALS SENSING CLASSES.
pub struct TableArgs {
    pub asset: ObjectAsset,
    pub model: FieldModel,
    pub trials: usize,
    pub sensing: Sensing,
    pub classes: &'static [StableClass],
}

/// Reads the command line of `usage` (the program's name and its arguments), which takes
/// `extra` arguments after the five: those five and the ones after them; an error names the
/// argument at fault.
pub fn table_args(
    usage: &str,
    extra: std::ops::RangeInclusive<usize>,
) -> anyhow::Result<(TableArgs, Vec<String>)> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(extra.contains(&args.len().saturating_sub(6)) && args.len() >= 6, "usage: {usage}");
    let trials: usize = args[3].parse()?;
    anyhow::ensure!((1..=1000).contains(&trials), "TRIALS {trials} is not in 1..=1000");
    let sensing = match args[4].as_str() {
        "noisy" => Sensing::Noisy,
        "clean" => Sensing::Clean,
        s => anyhow::bail!("SENSING {s} is neither noisy nor clean"),
    };
    let classes: &'static [StableClass] = match args[5].as_str() {
        "upright" => &[StableClass::Upright],
        "all" => &[StableClass::Upright, StableClass::Sideways, StableClass::UpsideDown],
        s => anyhow::bail!("CLASSES {s} is neither upright nor all"),
    };
    let five = TableArgs {
        asset: ObjectAsset::load(&args[1])?,
        model: FieldModel::load(&args[2])?,
        trials,
        sensing,
        classes,
    };
    Ok((five, args[6..].to_vec()))
}

/// The protocol's defaults with 16 planner seeds and every seed's grasp tried for the centring.
pub fn sixteen_seeds() -> RealWorldOptions {
    let mut options = RealWorldOptions::default();
    options.reach.planner.seeds = 16;
    options.reach.centre.candidates = 16;
    options
}
