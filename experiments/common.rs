//! The command line every experiment program shares: `PROGRAM CONFIG.toml`, and `--help`.

/// The config path of `PROGRAM CONFIG.toml` (`default` when none is given and there is one);
/// `None` after printing the usage and `about` for `-h` or `--help`.
pub fn config_path(program: &str, about: &str, default: Option<&str>) -> anyhow::Result<Option<String>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = format!(
        "usage: {program} CONFIG.toml{}\n\n{about}\n\nThe configs: experiments/configs/{program}/ (experiments/README.md says what each asks).",
        default.map_or(String::new(), |d| format!("   (default: {d})"))
    );
    match args.as_slice() {
        [flag] if flag == "-h" || flag == "--help" => {
            println!("{usage}");
            Ok(None)
        }
        [path] => Ok(Some(path.clone())),
        [] => match default {
            Some(d) => Ok(Some(d.to_string())),
            None => anyhow::bail!("{usage}"),
        },
        _ => anyhow::bail!("{usage}"),
    }
}

/// What every program that trains or evaluates fields does first: the log ([`ngdf::init_logging`]) and
/// subnormal floats flushed to zero (they made late training epochs slow).
#[allow(dead_code)] // the encoder program logs without flushing (see its main)
pub fn start() {
    ngdf::model::flush_subnormals();
    ngdf::init_logging();
}
