//! Every executive configuration shipped in `configs/` (quoted by README and
//! the scripts) loads and validates, and sets what its comments promise.

use std::path::Path;

use tunnel_executive::config::Config;

fn load(name: &str) -> Config {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("configs")
        .join(name);
    Config::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn every_shipped_config_loads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let cfg =
                Config::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            cfg.validate()
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            n += 1;
        }
    }
    assert!(n >= 2, "only {n} configs in {}", dir.display());
}

#[test]
fn rt_configs_ask_for_fifo_pinning_and_locked_memory() {
    for name in ["certify.toml", "fly-rt.toml"] {
        let rt = load(name).rt;
        assert_eq!(
            (rt.priority, rt.cpu, rt.mlockall),
            (Some(80), Some(1), true),
            "{name}"
        );
        // Best effort on machines without the privilege or the CPU.
        assert!(!rt.required, "{name}");
    }
    assert!(load("certify.toml").frame.align_to_scan);
}
