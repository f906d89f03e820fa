//! Helpers shared by the end-to-end tests of the `tunnel` command line.

/// Runs `tunnel ARGS` and checks it fails with `expect` in its error output.
pub fn assert_refused(args: &[&str], expect: &str) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .args(args)
        .output()
        .expect("run tunnel");
    assert!(!out.status.success(), "{args:?} succeeded");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(expect), "{args:?}: {err}");
}
