//! `uavmp submit / status / result`: the planner stack over its zenoh front door
//! (docs/protocol.md). A client session connects to the stack (tcp/127.0.0.1:7447 unless
//! `--connect` or `--zenoh-config` say otherwise); replies are JSON.

use crate::output::ExportOpts;
use anyhow::{Context, Result, anyhow, bail};
use serde_json::Value;
use std::path::Path;
use std::time::Duration;
use uavmp_bus::process::ZenohFlags;
use uavmp_bus::{keys, net};
use uavmp_model::InputError;
use zenoh::Wait;

/// Zenoh options, named as in the zenoh tools, and how long to wait for answers.
#[derive(clap::Args, Debug, Clone)]
pub struct ZenohOpts {
    #[command(flatten)]
    pub zenoh: ZenohFlags,
    /// How long to wait for each answer of the stack, in seconds.
    #[arg(long, default_value = "30", value_parser = uavmp_bus::process::seconds)]
    pub timeout_s: Duration,
    /// The client this is: its missions are its own (docs/protocol.md). Under access control
    /// it must be the common name of the certificate in the configuration; default: the
    /// configuration's `metadata.uavmp_client` (which `uavmp certs` writes), else
    /// `anonymous`.
    #[arg(long)]
    pub client: Option<String>,
}

impl ZenohOpts {
    fn session(&self) -> Result<zenoh::Session> {
        net::open_session(&self.zenoh.args("client", false), Duration::from_secs(0)).map_err(|e| {
            anyhow!(
                "cannot reach the uavmp stack at {}: {e}; start it with orchestration/up.sh and pass its client configuration (-c orchestration/run/tls/zenoh-client.json5; with up.sh --insecure, none), or name another stack with -c FILE or -e ENDPOINT",
                self.endpoints()
            )
        })
    }

    fn endpoints(&self) -> String {
        let a = self.zenoh.args("client", false);
        if a.connect.is_empty() {
            "the config file's endpoints".into()
        } else {
            a.connect.join(", ")
        }
    }

    fn timeout(&self) -> Duration {
        self.timeout_s
    }

    /// The client name: `--client`, else the configuration's, else [`keys::ANONYMOUS`].
    fn client(&self) -> Result<String> {
        let name = match &self.client {
            Some(c) => c.clone(),
            None => self
                .zenoh
                .args("client", false)
                .config()
                .ok()
                .and_then(|c| c.get_json("metadata").ok())
                .and_then(|j| serde_json::from_str::<Value>(&j).ok())
                .and_then(|m| m.get("uavmp_client")?.as_str().map(String::from))
                .unwrap_or_else(|| keys::ANONYMOUS.to_string()),
        };
        if !keys::valid_id(&name) {
            bail!(InputError::single(
                "command line",
                "--client",
                format!("{name:?} must be 1-64 characters of A-Z a-z 0-9 _ . -")
            ));
        }
        Ok(name)
    }
}

/// One JSON answer of the front door.
fn ask(s: &zenoh::Session, key: &str, payload: Vec<u8>, timeout: Duration) -> Result<Value> {
    ask_with(s, key, payload, None, timeout)
}

fn ask_with(
    s: &zenoh::Session,
    key: &str,
    payload: Vec<u8>,
    attachment: Option<Vec<u8>>,
    timeout: Duration,
) -> Result<Value> {
    let answer = net::get_once_with(s, key, payload, attachment, timeout)
        .map_err(|e| anyhow!("{e}"))?
        .ok_or_else(|| {
            anyhow!(
                "no answer on {key} within {timeout:?}: is the stack up, and (under access control) is --client the name of your certificate?"
            )
        })?;
    let bytes = answer.unwrap_or_else(|e| e);
    serde_json::from_slice(&bytes).with_context(|| format!("the answer on {key} is not JSON"))
}

fn error_of(v: &Value) -> Option<&str> {
    v.get("error").and_then(Value::as_str)
}

/// Submits; with `wait`, writes the result and says whether every leg converged (true
/// without `wait`).
pub fn submit(
    mission: &Path,
    wait: bool,
    out: Option<&Path>,
    idempotency_key: Option<&str>,
    refine_rounds: Option<usize>,
    exports: &ExportOpts,
    z: &ZenohOpts,
) -> Result<bool> {
    let max = uavmp_model::validate::MAX_REFINE_ROUNDS as usize;
    if let Some(n) = refine_rounds
        && !(1..=max).contains(&n)
    {
        bail!(InputError::single(
            "command line",
            "--refine-rounds",
            format!("{n} is outside 1..={max}")
        ));
    }
    if let Some(k) = idempotency_key
        && !keys::valid_idempotency_key(k)
    {
        bail!(InputError::single(
            "command line",
            "--idempotency-key",
            format!("{k:?} must be 1-128 characters of A-Z a-z 0-9 _ . - :")
        ));
    }
    // Everything that can be checked here is checked before the stack is asked.
    let mut text = uavmp_model::read_text_file(mission)?;
    let m = uavmp_model::parse_mission(&mission.display().to_string(), &text)?;
    if let Some(n) = refine_rounds {
        // The mission's own field, set in its text: the rest of the document is sent as written.
        let mut doc: Value = serde_json::from_str(&text)?;
        doc["refine_rounds"] = n.into();
        text = serde_json::to_string_pretty(&doc)?;
    }
    if !exports.export.is_empty() && m.origin.is_none() && exports.origin.is_none() {
        bail!(InputError::single(
            "command line",
            "--export",
            "the mission has no `origin`: give one with --origin LAT,LON[,ALT_AMSL]"
        ));
    }
    let out = out.unwrap_or(Path::new("out"));
    if wait {
        crate::output::check_out_dir(out)?;
    }
    let bytes = text.into_bytes();
    let client = z.client()?;
    let s = z.session()?;
    let v = ask_with(
        &s,
        &keys::submit(&client),
        bytes,
        idempotency_key.map(|k| k.as_bytes().to_vec()),
        z.timeout(),
    )?;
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
        .declare_subscriber(keys::events(&client, &id))
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let bar = crate::progress::Progress::new();
    loop {
        let st = ask(&s, &keys::status(&client, &id), Vec::new(), z.timeout());
        let st = st.inspect_err(|_| bar.finish())?;
        if let Some(e) = error_of(&st) {
            bar.finish();
            bail!("status of {id}: {e}");
        }
        let state = st["state"].as_str().unwrap_or("?").to_string();
        let done = st["legs_done"].as_u64().unwrap_or(0) as usize;
        let total = st["legs_total"].as_u64().unwrap_or(0) as usize;
        bar.show(&state, done, total);
        match state.as_str() {
            "done" => break,
            "failed" => {
                bar.finish();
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
    bar.finish();
    let v = fetch_result(&s, &client, &id, Some(out), exports, z)?;
    Ok(v["all_legs_converged"].as_bool() == Some(true))
}

pub fn status(id: &str, z: &ZenohOpts) -> Result<()> {
    if !keys::valid_id(id) {
        bail!(InputError::single(
            "ID",
            "",
            format!("{id:?} is not a mission id")
        ));
    }
    let client = z.client()?;
    let s = z.session()?;
    let v = ask(&s, &keys::status(&client, id), Vec::new(), z.timeout())?;
    println!("{}", serde_json::to_string_pretty(&v)?);
    if let Some(e) = error_of(&v) {
        bail!("{e}");
    }
    Ok(())
}

pub fn result(id: &str, out: Option<&Path>, exports: &ExportOpts, z: &ZenohOpts) -> Result<()> {
    if !keys::valid_id(id) {
        bail!(InputError::single(
            "ID",
            "",
            format!("{id:?} is not a mission id")
        ));
    }
    if let Some(dir) = out {
        crate::output::check_out_dir(dir)?;
    }
    let client = z.client()?;
    let s = z.session()?;
    fetch_result(&s, &client, id, out, exports, z).map(|_| ())
}

/// Prints the result, or writes it into `out`; the result document.
fn fetch_result(
    s: &zenoh::Session,
    client: &str,
    id: &str,
    out: Option<&Path>,
    exports: &ExportOpts,
    z: &ZenohOpts,
) -> Result<Value> {
    let v = ask(s, &keys::result(client, id), Vec::new(), z.timeout())?;
    if let Some(e) = error_of(&v) {
        bail!("{e}");
    }
    let Some(dir) = out else {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(v);
    };
    let written = crate::output::write_result(dir, &v, exports)?;
    println!(
        "result: {} (+ {} more files: one CSV per leg and the exports)",
        written[0].display(),
        written.len() - 1
    );
    Ok(v)
}
