//! Every config reader on arbitrary text: the job config, Table I's config, the reach settings
//! (planner, goal sets, execution, cameras), the encoder pretraining's and a job plan's JSON. Each
//! must answer with a checked value or an error, never panic, and an error must stay short
//! however long the input (no value echoed whole). The first byte picks the reader.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&which, bytes)) = data.split_first() else { return };
    let Ok(text) = std::str::from_utf8(bytes) else { return };
    let error = match which % 5 {
        0 => ngdf::jobs::JobConfig::from_toml(text, "fuzz").err(),
        1 => ngdf::pipeline::table1::Config::from_toml(text, "fuzz").err(),
        2 => ngdf::io::parse_toml::<ngdf::eval::ReachOptions>(text, "fuzz").and_then(|o| o.check()).err(),
        3 => ngdf::io::parse_toml::<ngdf::model::pretrain::artifact::PretrainConfig>(text, "fuzz")
            .and_then(|c| c.check())
            .err(),
        _ => serde_json::from_str::<ngdf::jobs::Plan>(text).err().map(|e| ngdf::Error::invalid("plan", e.to_string())),
    };
    if let Some(e) = error {
        let message = e.to_string();
        assert!(message.len() <= 4096 + text.len().min(4096), "an error of {} bytes", message.len());
    }
});
