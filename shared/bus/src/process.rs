//! What every stage process (`edge-cost`, `assigner`, `gpm-worker`) takes on its command
//! line — its id, the zenoh options as the zenoh tools name them, this host's id, its thread
//! count — and how they turn into a session's options.

use crate::net::{BusError, ZenohArgs};
use std::path::PathBuf;
use std::time::Duration;

/// The longest time a command-line option may name: one week.
pub const MAX_SECONDS: f64 = 7.0 * 86_400.0;

/// A clap value parser for a time in seconds: a finite number in (0, one week].
pub fn seconds(text: &str) -> Result<Duration, String> {
    let v: f64 = text
        .trim()
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .ok_or_else(|| format!("{text:?} is not a number of seconds"))?;
    if !(v > 0.0 && v <= MAX_SECONDS) {
        return Err(format!(
            "{text} s is outside (0, {MAX_SECONDS}] (seconds, at most a week)"
        ));
    }
    Ok(Duration::from_secs_f64(v))
}

/// What a stage process does first: checks that its id and host id are single key chunks
/// and removes the iceoryx2 resources that dead processes left behind.
pub fn start(kind: &str, id: &str, host: &str) -> Result<(), BusError> {
    if !crate::keys::valid_id(id) || !crate::keys::valid_id(host) {
        return Err(BusError::Other(format!(
            "{kind}: id {id:?} and host id {host:?} must be 1-64 characters of A-Z a-z 0-9 _ . -"
        )));
    }
    let cleaned = crate::local::clean_stale_resources();
    if cleaned > 0 {
        println!("{kind} {id}: removed the iceoryx2 resources of {cleaned} dead processes");
    }
    Ok(())
}

#[derive(Debug, Clone, clap::Args)]
pub struct ProcessArgs {
    /// Process id, unique in the stack (1-64 of A-Z a-z 0-9 _ . -); default: host name + pid.
    #[arg(long)]
    pub id: Option<String>,
    /// A zenoh JSON5 config file.
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// Endpoints to connect to (default without a config file: tcp/127.0.0.1:7447).
    #[arg(short = 'e', long)]
    pub connect: Vec<String>,
    /// This host's id (default: /etc/machine-id); processes with the same id exchange bulk
    /// data through iceoryx2 shared memory.
    #[arg(long)]
    pub host_id: Option<String>,
    /// Threads of the process's compute pool.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
}

impl ProcessArgs {
    /// The id: `--id`, else `<host name>-<pid>` (or `<fallback>-<pid>`).
    pub fn id(&self, fallback: &str) -> String {
        self.id.clone().unwrap_or_else(|| {
            let host = std::fs::read_to_string("/etc/hostname").unwrap_or_default();
            let host: String = host
                .trim()
                .chars()
                .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
                .take(40)
                .collect();
            format!(
                "{}-{}",
                if host.is_empty() { fallback } else { &host },
                std::process::id()
            )
        })
    }

    /// Client mode on tcp/127.0.0.1:7447 unless a config file or `--connect` says otherwise.
    pub fn zenoh(&self) -> ZenohArgs {
        let connect = if self.connect.is_empty() && self.zenoh_config.is_none() {
            vec!["tcp/127.0.0.1:7447".to_string()]
        } else {
            self.connect.clone()
        };
        ZenohArgs {
            config: self.zenoh_config.clone(),
            connect,
            listen: Vec::new(),
            mode: self.zenoh_config.is_none().then(|| "client".to_string()),
        }
    }

    pub fn host_id(&self) -> String {
        self.host_id.clone().unwrap_or_else(crate::local::host_id)
    }

    /// Sizes rayon's global pool.
    pub fn init_threads(&self) {
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads.max(1))
            .build_global();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_takes_finite_positive_times_up_to_a_week() {
        assert_eq!(seconds("30").unwrap(), Duration::from_secs(30));
        assert_eq!(seconds("0.25").unwrap(), Duration::from_millis(250));
        for bad in ["nan", "inf", "-1", "0", "1e20", "", "ten"] {
            let e = seconds(bad).unwrap_err();
            assert!(e.contains("second"), "{bad}: {e}");
        }
    }
}
