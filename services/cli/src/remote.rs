//! `uavmp submit / status / result`: the planner stack over its zenoh front door
//! (docs/protocol.md). A client session connects to the stack (tcp/127.0.0.1:7447 unless
//! `--connect` or `--zenoh-config` say otherwise); replies are JSON.

use anyhow::{Context, Result, anyhow, bail};
use serde_json::Value;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use uavmp_bus::{ZenohArgs, keys, net};
use uavmp_model::InputError;
use zenoh::Wait;

/// Zenoh options, named as in the zenoh tools.
#[derive(clap::Args, Debug, Clone)]
pub struct ZenohOpts {
    /// A zenoh JSON5 config file.
    #[arg(long, global = false)]
    pub zenoh_config: Option<PathBuf>,
    /// Endpoint of the stack (default without a config file: tcp/127.0.0.1:7447).
    #[arg(short = 'e', long, global = false)]
    pub connect: Vec<String>,
    /// How long to wait for each answer of the stack, in seconds.
    #[arg(long, default_value = "30", value_parser = uavmp_bus::process::seconds, global = false)]
    pub timeout_s: Duration,
}

impl ZenohOpts {
    fn session(&self) -> Result<zenoh::Session> {
        let connect = if self.connect.is_empty() && self.zenoh_config.is_none() {
            vec!["tcp/127.0.0.1:7447".to_string()]
        } else {
            self.connect.clone()
        };
        let args = ZenohArgs {
            config: self.zenoh_config.clone(),
            connect,
            listen: Vec::new(),
            mode: self.zenoh_config.is_none().then(|| "client".to_string()),
        };
        net::open_session(&args, Duration::from_secs(0))
            .map_err(|e| anyhow!("cannot reach the uavmp stack: {e}"))
    }

    fn timeout(&self) -> Duration {
        self.timeout_s
    }
}

/// One JSON answer of the front door.
fn ask(s: &zenoh::Session, key: &str, payload: Vec<u8>, timeout: Duration) -> Result<Value> {
    let answer = net::get_once(s, key, payload, timeout)
        .map_err(|e| anyhow!("{e}"))?
        .ok_or_else(|| anyhow!("no answer on {key} within {timeout:?}: is the stack up?"))?;
    let bytes = answer.unwrap_or_else(|e| e);
    serde_json::from_slice(&bytes).with_context(|| format!("the answer on {key} is not JSON"))
}

fn error_of(v: &Value) -> Option<&str> {
    v.get("error").and_then(Value::as_str)
}

/// Submits; with `wait`, writes the result and says whether every leg converged (true
/// without `wait`).
pub fn submit(mission: &Path, wait: bool, out: Option<&Path>, z: &ZenohOpts) -> Result<bool> {
    let bytes = std::fs::read(mission).map_err(|e| {
        InputError::single(
            &mission.display().to_string(),
            "",
            format!("cannot read: {e}"),
        )
    })?;
    let s = z.session()?;
    let v = ask(&s, keys::SUBMIT, bytes, z.timeout())?;
    if let Some(e) = error_of(&v) {
        bail!(InputError::single(
            &mission.display().to_string(),
            "",
            format!("refused by the stack: {e}")
        ));
    }
    let id = v
        .get("mission_id")
        .and_then(Value::as_str)
        .ok_or_else(|| anyhow!("the answer has no mission_id: {v}"))?
        .to_string();
    println!("{id}");
    if !wait {
        return Ok(true);
    }
    let events = s
        .declare_subscriber(keys::events(&id))
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let mut last = (String::new(), usize::MAX, 0);
    let t0 = Instant::now();
    loop {
        let st = ask(&s, &keys::status(&id), Vec::new(), z.timeout())?;
        if let Some(e) = error_of(&st) {
            bail!("status of {id}: {e}");
        }
        let state = st["state"].as_str().unwrap_or("?").to_string();
        let done = st["legs_done"].as_u64().unwrap_or(0) as usize;
        let total = st["legs_total"].as_u64().unwrap_or(0) as usize;
        if (state.clone(), done, total) != last {
            progress_bar(&state, done, total, t0.elapsed());
            last = (state.clone(), done, total);
        }
        match state.as_str() {
            "done" => break,
            "failed" => {
                eprintln!();
                bail!(
                    "mission {id} failed: {}",
                    st["reason"].as_str().unwrap_or("no reason given")
                );
            }
            _ => {}
        }
        // An event wakes us early; the status poll is the truth.
        let _ = events.recv_timeout(Duration::from_millis(500));
        while let Ok(Some(_)) = events.try_recv() {}
    }
    eprintln!();
    let v = fetch_result(&s, &id, Some(out.unwrap_or(Path::new("out"))), z)?;
    Ok(v["all_legs_converged"].as_bool() == Some(true))
}

fn progress_bar(state: &str, done: usize, total: usize, elapsed: Duration) {
    let width = 30;
    let filled = (done * width).checked_div(total).unwrap_or(0).min(width);
    let mut err = std::io::stderr().lock();
    let _ = write!(
        err,
        "\r{:<9} [{}{}] {done}/{total} legs  {:.0} s ",
        state,
        "#".repeat(filled),
        "-".repeat(width - filled),
        elapsed.as_secs_f64()
    );
    let _ = err.flush();
}

pub fn status(id: &str, z: &ZenohOpts) -> Result<()> {
    if !keys::valid_id(id) {
        bail!(InputError::single(
            "ID",
            "",
            format!("{id:?} is not a mission id")
        ));
    }
    let s = z.session()?;
    let v = ask(&s, &keys::status(id), Vec::new(), z.timeout())?;
    println!("{}", serde_json::to_string_pretty(&v)?);
    if let Some(e) = error_of(&v) {
        bail!("{e}");
    }
    Ok(())
}

pub fn result(id: &str, out: Option<&Path>, z: &ZenohOpts) -> Result<()> {
    if !keys::valid_id(id) {
        bail!(InputError::single(
            "ID",
            "",
            format!("{id:?} is not a mission id")
        ));
    }
    let s = z.session()?;
    fetch_result(&s, id, out, z).map(|_| ())
}

/// Prints the result, or writes it into `out`; the result document.
fn fetch_result(s: &zenoh::Session, id: &str, out: Option<&Path>, z: &ZenohOpts) -> Result<Value> {
    let v = ask(s, &keys::result(id), Vec::new(), z.timeout())?;
    if let Some(e) = error_of(&v) {
        bail!("{e}");
    }
    let Some(dir) = out else {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(v);
    };
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let file = dir.join("result.json");
    std::fs::write(&file, serde_json::to_string_pretty(&v)?)
        .with_context(|| format!("cannot write {}", file.display()))?;
    let legs = v["legs"].as_array().cloned().unwrap_or_default();
    for l in &legs {
        let csv = dir.join(format!("leg-uav{}-{}.csv", l["uav"], l["index"]));
        std::fs::write(&csv, samples_csv(&l["trajectory"]))
            .with_context(|| format!("cannot write {}", csv.display()))?;
    }
    println!(
        "result: {} (+ {} CSV files, one per leg)",
        file.display(),
        legs.len()
    );
    Ok(v)
}

/// The CSV of `uavmp plan` (`t_s`, states, controls) from a leg's JSON.
fn samples_csv(t: &Value) -> String {
    let names = |k: &str| -> Vec<String> {
        t[k].as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|n| n.as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default()
    };
    let mut s = String::from("t_s");
    for n in names("state_names")
        .iter()
        .chain(names("control_names").iter())
    {
        s.push(',');
        s.push_str(n);
    }
    s.push('\n');
    let smp = &t["samples"];
    let empty = Vec::new();
    let ts = smp["t_s"].as_array().unwrap_or(&empty);
    for (i, tv) in ts.iter().enumerate() {
        // f64's Display, as `uavmp plan` writes its CSV
        s.push_str(&format!("{}", tv.as_f64().unwrap_or(f64::NAN)));
        for col in ["state", "control"] {
            for v in smp[col][i].as_array().unwrap_or(&empty) {
                s.push_str(&format!(",{}", v.as_f64().unwrap_or(f64::NAN)));
            }
        }
        s.push('\n');
    }
    s
}
