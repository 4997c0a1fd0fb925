//! A zenoh router for the multi-process tests: zenoh in router mode from a JSON5 config
//! file (the stack's own `orchestration/zenoh/router.json5`), with `--listen ENDPOINT`
//! replacing the file's endpoints, as `zenohd -c FILE -l ENDPOINT` would run it. Prints
//! `router ready` and routes until killed.

use std::path::PathBuf;
use uavmp_bus::{ZenohArgs, open_session};

fn main() {
    let mut args = std::env::args().skip(1);
    let (mut config, mut listen) = (None, Vec::new());
    while let Some(a) = args.next() {
        match (a.as_str(), args.next()) {
            ("--config", Some(v)) => config = Some(PathBuf::from(v)),
            ("--listen", Some(v)) => listen.push(v),
            _ => {
                eprintln!("usage: zenoh-router --config FILE [--listen ENDPOINT]...");
                std::process::exit(2);
            }
        }
    }
    let z = ZenohArgs {
        config,
        listen,
        ..ZenohArgs::default()
    };
    let _session = match open_session(&z, std::time::Duration::from_secs(10)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("zenoh-router: {e}");
            std::process::exit(1);
        }
    };
    println!("router ready");
    loop {
        std::thread::park();
    }
}
