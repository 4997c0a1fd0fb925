//! `uavmp certs`: a deployment's development certificate authority, a certificate per
//! identity (coordinator, edge-cost, assigner, worker, client) signed by it, and the zenoh
//! configurations that use them for mutually authenticated TLS (docs/deploy.md "Secured
//! stack"). Made with rcgen on the ring provider zenoh's TLS already builds; no network.
//! The CA is made once and reused: identities added later are signed by the same CA.

use anyhow::{Context, Result, bail};
use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose, IsCa,
    KeyPair, KeyUsagePurpose, date_time_ymd,
};
use std::path::{Path, PathBuf};
use uavmp_model::InputError;

/// The identities of a stack: the coordinator listens, every other one connects.
pub const DEFAULT_NAMES: [&str; 5] = ["coordinator", "edge-cost", "assigner", "worker", "client"];

fn year_now() -> i32 {
    let s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    1970 + (s / 31_556_952) as i32
}

fn validity(p: &mut CertificateParams) {
    let y = year_now();
    p.not_before = date_time_ymd(y - 1, 1, 1);
    p.not_after = date_time_ymd(y + 2, 1, 1);
}

fn ca_params() -> CertificateParams {
    let mut p = CertificateParams::default();
    let mut dn = DistinguishedName::new();
    dn.push(DnType::CommonName, "uavmp development CA");
    dn.push(DnType::OrganizationName, "uavmp deployment");
    p.distinguished_name = dn;
    p.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    p.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    validity(&mut p);
    p
}

fn write_private(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600))
            .with_context(|| format!("cannot restrict {}", path.display()))?;
    }
    Ok(())
}

fn valid_name(n: &str) -> bool {
    !n.is_empty()
        && n.len() <= 64
        && n.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

/// Makes (or completes) the folder `dir`; the files it wrote.
pub fn certs(
    dir: &Path,
    hosts: &[String],
    names: &[String],
    endpoint: &str,
) -> Result<Vec<PathBuf>> {
    let names: Vec<String> = if names.is_empty() {
        DEFAULT_NAMES.iter().map(|s| s.to_string()).collect()
    } else {
        names.to_vec()
    };
    if let Some(n) = names.iter().find(|n| !valid_name(n)) {
        bail!(InputError::single(
            "command line",
            "NAME",
            format!("{n:?} must be 1-64 of A-Z a-z 0-9 - _")
        ));
    }
    if !endpoint.starts_with("tls/") {
        bail!(InputError::single(
            "command line",
            "--endpoint",
            format!("{endpoint:?} is not a tls/HOST:PORT endpoint")
        ));
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let dir = dir
        .canonicalize()
        .with_context(|| format!("cannot resolve {}", dir.display()))?;
    let mut written = Vec::new();
    let (ca_pem, ca_key_pem) = (dir.join("ca.pem"), dir.join("ca-key.pem"));
    let ca_key = if ca_key_pem.exists() && ca_pem.exists() {
        let text = std::fs::read_to_string(&ca_key_pem)?;
        KeyPair::from_pem(&text)
            .with_context(|| format!("{} is not a private key", ca_key_pem.display()))?
    } else {
        let key = KeyPair::generate()?;
        let cert = ca_params().self_signed(&key)?;
        std::fs::write(&ca_pem, cert.pem())?;
        write_private(&ca_key_pem, &key.serialize_pem())?;
        written.extend([ca_pem.clone(), ca_key_pem.clone()]);
        key
    };
    // The issuer: the CA's name and key (a certificate made again from them signs as the
    // stored one does: verification uses the issuer's name and public key).
    let ca = ca_params().self_signed(&ca_key)?;
    for name in &names {
        let (cert_path, key_path) = (
            dir.join(format!("{name}.pem")),
            dir.join(format!("{name}-key.pem")),
        );
        if !(cert_path.exists() && key_path.exists()) {
            let mut p = CertificateParams::new(hosts.to_vec())?;
            let mut dn = DistinguishedName::new();
            dn.push(DnType::CommonName, name.as_str());
            dn.push(DnType::OrganizationName, "uavmp deployment");
            p.distinguished_name = dn;
            p.key_usages = vec![
                KeyUsagePurpose::DigitalSignature,
                KeyUsagePurpose::KeyEncipherment,
            ];
            p.extended_key_usages = vec![
                ExtendedKeyUsagePurpose::ServerAuth,
                ExtendedKeyUsagePurpose::ClientAuth,
            ];
            validity(&mut p);
            let key = KeyPair::generate()?;
            let cert = p.signed_by(&key, &ca, &ca_key)?;
            std::fs::write(&cert_path, cert.pem())?;
            write_private(&key_path, &key.serialize_pem())?;
            written.extend([cert_path.clone(), key_path.clone()]);
        }
    }
    // Every identity of the folder (also those of earlier runs), for the coordinator's
    // access control; then each one's configuration.
    let mut all: Vec<String> = std::fs::read_dir(&dir)?
        .flatten()
        .filter_map(|e| e.file_name().into_string().ok())
        .filter_map(|f| f.strip_suffix(".pem").map(String::from))
        .filter(|n| n != "ca" && !n.ends_with("-key") && valid_name(n))
        .collect();
    all.sort();
    // The coordinator's access control names every identity: rewrite it as well.
    let mut configs = names.clone();
    if all.iter().any(|n| n == "coordinator") && !configs.iter().any(|n| n == "coordinator") {
        configs.push("coordinator".into());
    }
    for name in &configs {
        let config = dir.join(format!("zenoh-{name}.json5"));
        std::fs::write(&config, zenoh_config(name, &dir, endpoint, &all))?;
        written.push(config);
    }
    Ok(written)
}

/// What an identity may do, by its name: `worker…`, `edge-cost…`, `assigner…`,
/// `operator…` (a client that may also read the coordinator's stats), else a client.
fn role(name: &str) -> &'static str {
    for r in ["worker", "edge-cost", "assigner", "operator", "coordinator"] {
        if name.starts_with(r) {
            return r;
        }
    }
    "client"
}

/// The coordinator's zenoh access control (default deny), by certificate common name:
/// each client may only ask the front door in its own namespace `uavmp/clients/<its
/// name>/**` (submit, status, result) and subscribe to its own missions' events there — no
/// queryables, no tokens, nobody else's keys; workers and stage processes may only declare
/// their token and answer their jobs; only the coordinator sends jobs; only operators read
/// the stats.
fn access_control(all: &[String]) -> String {
    let rule = |id: &str, msgs: &[&str], flow: &str, keys: &[&str]| {
        format!(
            "      {{ id: \"{id}\", permission: \"allow\", flows: [\"{flow}\"], messages: {}, key_exprs: {} }},\n",
            serde_json::to_string(msgs).unwrap(),
            serde_json::to_string(keys).unwrap()
        )
    };
    let mut rules = String::new();
    let clients: Vec<&str> = all
        .iter()
        .map(String::as_str)
        .filter(|n| matches!(role(n), "client" | "operator"))
        .collect();
    for n in &clients {
        let own = uavmp_bus::keys::client_all(n);
        rules += &rule(
            &format!("client-in-{n}"),
            &["query", "declare_subscriber"],
            "ingress",
            &[&own],
        );
        rules += &rule(
            &format!("client-out-{n}"),
            &["reply", "put"],
            "egress",
            &[&own],
        );
    }
    rules += &rule(
        "front-door-out",
        &["declare_queryable"],
        "egress",
        &[uavmp_bus::keys::FRONT_DOOR_ALL],
    );
    rules += &rule(
        "stats-in",
        &["query"],
        "ingress",
        &["uavmp/coordinator/stats"],
    );
    rules += &rule(
        "stats-out",
        &["reply", "declare_queryable"],
        "egress",
        &["uavmp/coordinator/stats"],
    );
    for (r, token, jobs) in [
        ("worker", "uavmp/workers/*", "uavmp/jobs/*"),
        ("edge-cost", "uavmp/edge-cost/*/*", "uavmp/jobs/edge-cost/*"),
        ("assigner", "uavmp/assigner/*/*", "uavmp/jobs/assigner/*"),
    ] {
        rules += &rule(
            &format!("{r}-in-token"),
            &["liveliness_token"],
            "ingress",
            &[token],
        );
        rules += &rule(
            &format!("{r}-in-jobs"),
            &["declare_queryable", "reply"],
            "ingress",
            &[jobs],
        );
        rules += &rule(&format!("{r}-out-jobs"), &["query"], "egress", &[jobs]);
        rules += &rule(
            &format!("{r}-out-token"),
            &["declare_liveliness_subscriber", "liveliness_query"],
            "egress",
            &[token],
        );
    }
    let names_of = |r: &str| -> Vec<&str> {
        all.iter()
            .map(String::as_str)
            .filter(|n| role(n) == r)
            .collect()
    };
    let mut subjects = String::new();
    let mut policies = String::new();
    // One subject per client, for rules of its own namespace.
    for n in &clients {
        let mut ids = vec![
            format!("client-in-{n}"),
            format!("client-out-{n}"),
            "front-door-out".to_string(),
        ];
        if role(n) == "operator" {
            ids.extend(["stats-in".to_string(), "stats-out".to_string()]);
        }
        subjects += &format!("      {{ id: \"client-{n}\", cert_common_names: [\"{n}\"] }},\n");
        policies += &format!(
            "      {{ rules: {}, subjects: [\"client-{n}\"] }},\n",
            serde_json::to_string(&ids).unwrap()
        );
    }
    for (r, rule_ids) in [
        (
            "worker",
            vec![
                "worker-in-token",
                "worker-in-jobs",
                "worker-out-jobs",
                "worker-out-token",
            ],
        ),
        (
            "edge-cost",
            vec![
                "edge-cost-in-token",
                "edge-cost-in-jobs",
                "edge-cost-out-jobs",
                "edge-cost-out-token",
            ],
        ),
        (
            "assigner",
            vec![
                "assigner-in-token",
                "assigner-in-jobs",
                "assigner-out-jobs",
                "assigner-out-token",
            ],
        ),
    ] {
        let names = names_of(r);
        if names.is_empty() {
            continue;
        }
        subjects += &format!(
            "      {{ id: \"{r}s\", cert_common_names: {} }},\n",
            serde_json::to_string(&names).unwrap()
        );
        policies += &format!(
            "      {{ rules: {}, subjects: [\"{r}s\"] }},\n",
            serde_json::to_string(&rule_ids).unwrap()
        );
    }
    format!(
        "  access_control: {{\n    enabled: true,\n    default_permission: \"deny\",\n    rules: [\n{rules}    ],\n    subjects: [\n{subjects}    ],\n    policies: [\n{policies}    ],\n  }},\n"
    )
}

/// The zenoh configuration of one identity: the coordinator a peer that listens with
/// mutual TLS, every other one a client that connects with its certificate.
fn zenoh_config(name: &str, dir: &Path, endpoint: &str, all: &[String]) -> String {
    let q = |p: PathBuf| serde_json::to_string(&p.display().to_string()).expect("a string encodes");
    let ca = q(dir.join("ca.pem"));
    let cert = q(dir.join(format!("{name}.pem")));
    let key = q(dir.join(format!("{name}-key.pem")));
    let ep = serde_json::to_string(endpoint).expect("a string encodes");
    if name == "coordinator" {
        format!(
            "// Written by `uavmp certs`: the coordinator listens with mutual TLS only.\n{{\n  mode: \"peer\",\n  listen: {{ endpoints: [{ep}] }},\n  connect: {{ endpoints: [] }},\n  scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: true }} }},\n  transport: {{ link: {{ tls: {{\n    root_ca_certificate: {ca},\n    listen_certificate: {cert},\n    listen_private_key: {key},\n    enable_mtls: true,\n    connect_certificate: {cert},\n    connect_private_key: {key},\n  }} }} }},\n{acl}}}\n",
            acl = access_control(all)
        )
    } else {
        // A client's name, for `uavmp submit/status/result` (their default `--client`).
        let metadata = if matches!(role(name), "client" | "operator") {
            format!("  metadata: {{ uavmp_client: \"{name}\" }},\n")
        } else {
            String::new()
        };
        format!(
            "// Written by `uavmp certs`: {name}, a client of the coordinator with its own certificate.\n{{\n{metadata}  mode: \"client\",\n  connect: {{ endpoints: [{ep}] }},\n  scouting: {{ multicast: {{ enabled: false }} }},\n  transport: {{ link: {{ tls: {{\n    root_ca_certificate: {ca},\n    connect_certificate: {cert},\n    connect_private_key: {key},\n    enable_mtls: true,\n  }} }} }},\n}}\n"
        )
    }
}
