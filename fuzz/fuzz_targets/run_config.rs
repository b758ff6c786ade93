//! The run config: any JSON gives a config or an error, and a config that parses writes back to itself.
#![no_main]

use artigraph::train::run::RunConfig;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(config) = serde_json::from_slice::<RunConfig>(data) else {
        return;
    };
    let _ = artigraph::train::run::features_of(&config, &config.gnn);
    let text = config.to_string();
    let again: RunConfig = serde_json::from_str(&text).expect("a written config reads back");
    assert_eq!(again.to_string(), text);
});
