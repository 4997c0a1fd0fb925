//! The coordinator binary refuses bad arguments with a message instead of starting (and
//! this test makes `cargo test` build the binary for the multi-process tests).

use std::process::Command;

#[test]
fn bad_arguments_are_refused() {
    let o = Command::new(env!("CARGO_BIN_EXE_coordinator"))
        .args(["--guess", "zz"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--guess"));
    let o = Command::new(env!("CARGO_BIN_EXE_coordinator"))
        .args(["--leg-timeout-s", "-1"])
        .output()
        .unwrap();
    assert!(!o.status.success());
}
