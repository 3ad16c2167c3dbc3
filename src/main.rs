//! `ngdf`: the command-line front end. Each subcommand composes library stages; no maths here.

ngdf::use_mimalloc!();

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    ngdf::model::flush_subnormals();
    ngdf::init_logging();

    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            // Causes the message above already quotes (an io error inside ours) are not repeated.
            let mut shown = e.to_string();
            for cause in e.chain().skip(1) {
                let text = cause.to_string();
                if !shown.contains(&text) {
                    eprintln!("  caused by: {text}");
                    shown = text;
                }
            }
            ExitCode::FAILURE
        }
    }
}
