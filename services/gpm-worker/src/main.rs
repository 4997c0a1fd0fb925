//! `gpm-worker`: parses arguments and runs the worker library (docs/deploy.md).

use clap::Parser;
use std::path::PathBuf;
use uavmp_bus::ZenohArgs;

#[derive(Parser)]
#[command(
    name = "gpm-worker",
    version,
    about = "uavmp GPM worker: solves legs sent by the coordinator"
)]
struct Args {
    /// Worker id, unique in the stack (1-64 of A-Z a-z 0-9 _ . -); default: host name + pid.
    #[arg(long)]
    id: Option<String>,
    /// A zenoh JSON5 config file.
    #[arg(long)]
    zenoh_config: Option<PathBuf>,
    /// Endpoints to connect to (default without a config file: tcp/127.0.0.1:7447).
    #[arg(short = 'e', long)]
    connect: Vec<String>,
    /// This host's id (default: /etc/machine-id); a coordinator with the same id gets the
    /// trajectories through iceoryx2 shared memory.
    #[arg(long)]
    host_id: Option<String>,
    /// Threads of the solver's pool.
    #[arg(long, default_value_t = 1)]
    threads: usize,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    rayon_threads(a.threads);
    let id = a.id.unwrap_or_else(|| {
        let host = std::fs::read_to_string("/etc/hostname").unwrap_or_default();
        let host: String = host
            .trim()
            .chars()
            .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
            .take(40)
            .collect();
        format!(
            "{}-{}",
            if host.is_empty() { "worker" } else { &host },
            std::process::id()
        )
    });
    let connect = if a.connect.is_empty() && a.zenoh_config.is_none() {
        vec!["tcp/127.0.0.1:7447".to_string()]
    } else {
        a.connect
    };
    uavmp_gpm_worker::run(uavmp_gpm_worker::Options {
        id,
        zenoh: ZenohArgs {
            config: a.zenoh_config.clone(),
            connect,
            listen: Vec::new(),
            mode: a.zenoh_config.is_none().then(|| "client".to_string()),
        },
        host_id: a.host_id.unwrap_or_else(uavmp_bus::local::host_id),
    })?;
    Ok(())
}

fn rayon_threads(n: usize) {
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(n.max(1))
        .build_global();
}
