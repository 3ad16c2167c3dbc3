//! Every config reader on arbitrary text (`ngdf::fuzzing::config_reader`: the job config,
//! Table I's config, the reach settings, the encoder pretraining's and a job plan's JSON). Each
//! must answer with a checked value or an error, never panic, and an error must stay short
//! however long the input (no value echoed whole). The first byte picks the reader.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ngdf::fuzzing::{config_error_cap, config_reader};

fuzz_target!(|data: &[u8]| {
    let Some((&which, bytes)) = data.split_first() else { return };
    let Ok(text) = std::str::from_utf8(bytes) else { return };
    if let Err(e) = config_reader(which, text) {
        let message = e.to_string();
        assert!(message.len() <= config_error_cap(text.len()), "an error of {} bytes", message.len());
    }
});
