//! The assigner binary refuses an id that is not a single key chunk instead of starting (and
//! this test makes `cargo test` build the binary, so that the multi-process tests never run
//! one left from an earlier build).

use std::process::Command;

#[test]
fn a_wildcard_id_is_refused() {
    let o = Command::new(env!("CARGO_BIN_EXE_assigner"))
        .args(["--id", "a/*", "--connect", "tcp/127.0.0.1:1"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("id \"a/*\""));
}
