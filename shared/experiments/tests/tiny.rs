//! Both experiments at a tiny size: every output exists and parses, the tables are computed
//! from the samples written (recomputed here independently), and an interrupted run resumes
//! without losing or repeating samples.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use uavmp_experiments::{RandomOptions, read_samples, run_paper, run_random};
use uavmp_paths::guess::GuessKind;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("uavmp-exp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn csv(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), header.len(), "{}: {l}", path.display());
            header
                .iter()
                .zip(f)
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

fn assert_figure(stem: &Path) {
    let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    let png = std::fs::read(stem.with_extension("png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

fn num(r: &BTreeMap<String, String>, k: &str) -> f64 {
    r[k].parse().unwrap_or_else(|_| panic!("{k} = {}", r[k]))
}

#[test]
fn random_study_at_a_tiny_size() {
    let out = dir("random");
    let opts = RandomOptions {
        samples_per_class: 1,
        seed: 3,
        guesses: vec![GuessKind::Si, GuessKind::Ci],
        missions: 1,
    };
    let r = run_random(&out, &opts, &|_, _| {}).unwrap();
    assert_eq!(r.samples, 12);
    assert_eq!(r.resumed, 0);
    let samples = read_samples(&out.join("samples.csv")).unwrap();
    assert_eq!(samples.len(), 12);
    for f in ["table5.csv", "figure11.csv", "figure12.csv", "missions.csv"] {
        assert!(!csv(&out.join(f)).is_empty(), "{f}");
    }
    assert_figure(&out.join("figure11-length-ratio"));
    assert_figure(&out.join("figure12-reach-optimum"));

    // Table 5 from the samples: mean guess time per method, and GPM from CI.
    let t5 = csv(&out.join("table5.csv"));
    for row in &t5 {
        let method = &row["method"];
        let v: Vec<f64> = if method == "GPM from CI" {
            samples
                .iter()
                .filter(|s| s.guess == "ci")
                .map(|s| s.gpm_ms)
                .collect()
        } else {
            samples
                .iter()
                .filter(|s| s.guess.to_uppercase() == *method)
                .map(|s| s.guess_ms)
                .collect()
        };
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        assert!(
            (num(row, "mean_ms") - mean).abs() <= 1e-3 * mean.max(1.0),
            "{method}"
        );
        assert_eq!(num(row, "samples") as usize, v.len());
    }
    // Figure 12 from the samples: the share of legs at the best optimum found.
    let mut best: BTreeMap<usize, f64> = BTreeMap::new();
    for s in samples.iter().filter(|s| s.converged()) {
        let b = best.entry(s.leg).or_insert(f64::INFINITY);
        *b = b.min(s.t_f_s);
    }
    for row in csv(&out.join("figure12.csv")) {
        let sel: Vec<_> = samples
            .iter()
            .filter(|s| s.class == row["class"] && s.guess.to_uppercase() == row["method"])
            .collect();
        let reached = sel
            .iter()
            .filter(|s| s.converged() && s.t_f_s <= best[&s.leg] + 0.1)
            .count();
        assert_eq!(num(&row, "reached_best") as usize, reached);
        assert_eq!(num(&row, "legs") as usize, sel.len());
    }
    // Figure 11 from the samples: guess length over flown length.
    for row in csv(&out.join("figure11.csv")) {
        let ratios: Vec<f64> = samples
            .iter()
            .filter(|s| {
                s.class == row["class"] && s.guess.to_uppercase() == row["method"] && s.converged()
            })
            .map(|s| s.guess_length_m / s.flown_length_m)
            .collect();
        if !ratios.is_empty() {
            let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
            assert!((num(&row, "mean_ratio") - mean).abs() < 1e-5);
        }
    }

    // An interruption: the last row cut short and two rows lost. The rerun redoes exactly
    // those and keeps the rest.
    let file = out.join("samples.csv");
    let text = std::fs::read_to_string(&file).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let kept = lines[..lines.len() - 2].join("\n");
    let cut = &lines[lines.len() - 2][..10];
    std::fs::write(&file, format!("{kept}\n{cut}")).unwrap();
    let r2 = run_random(&out, &opts, &|_, _| {}).unwrap();
    assert_eq!(r2.resumed, 10);
    let again = read_samples(&file).unwrap();
    assert_eq!(again.len(), 12);
    let mut keys: Vec<(usize, String)> = again.iter().map(|s| (s.leg, s.guess.clone())).collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), 12, "no sample lost or repeated");
    // Results are deterministic: the redone samples equal the first ones.
    for s in &again {
        let first = samples
            .iter()
            .find(|x| x.leg == s.leg && x.guess == s.guess)
            .unwrap();
        assert_eq!(
            first.t_f_s.to_bits() == s.t_f_s.to_bits() || (first.t_f_s - s.t_f_s).abs() < 1e-9,
            true
        );
    }
    // Other settings in the same folder are refused.
    let other = RandomOptions { seed: 4, ..opts };
    assert!(run_random(&out, &other, &|_, _| {}).is_err());
}

#[test]
fn paper_experiment_writes_its_tables_and_figures() {
    let out = dir("paper");
    let r = run_paper(&out, &|_, _| {}).unwrap();
    assert!(r.all_legs_converged);
    assert!(r.our_objective <= r.article_objective.unwrap() + 1e-9);
    let t4 = csv(&out.join("table4.csv"));
    let ours_f = t4
        .iter()
        .find(|r| r["assignment"] == "ours" && r["uav"] == "F")
        .unwrap();
    assert!((num(ours_f, "cost_s") - r.our_objective).abs() < 1e-5);
    assert_eq!(
        t4.iter().filter(|r| r["assignment"] == "article").count(),
        6
    );
    for stem in [
        "figure8-cbc-paths",
        "figure9-trajectories",
        "figure10-states",
    ] {
        assert_figure(&out.join(stem));
    }
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("paper-result.json")).unwrap())
            .unwrap();
    assert_eq!(result["legs"].as_array().unwrap().len(), 8);
}
