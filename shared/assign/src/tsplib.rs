//! TSPLIB files (EUC_2D, NODE_COORD_SECTION) and the min-max mTSP benchmark built from them
//! (mTSPLib convention): m salesmen start and end at node 1, exact (unrounded) Euclidean
//! distances, objective = the longest tour, i.e. an MBMTSP with λ = 0 and idle cost 0.

use crate::problem::{Problem, UavCosts};
use thiserror::Error;

/// The numbers of salesmen the benchmark runs, and LKH-3's longest tour on each instance
/// for them (LKH-3 3.0.11, one run of 10,000 trials, rat99 1,000; docs/benchmarks.md).
pub const SALESMEN: [usize; 4] = [2, 3, 5, 7];
pub const LKH3_LONGEST_TOUR: [(&str, [f64; 4]); 4] = [
    ("eil51", [222.73, 159.57, 118.13, 112.07]),
    ("berlin52", [4110.21, 3069.59, 2440.92, 2440.92]),
    ("eil76", [280.85, 195.72, 142.88, 127.56]),
    ("rat99", [665.99, 517.72, 450.33, 436.73]),
];

#[derive(Debug, Clone, PartialEq)]
pub struct TspInstance {
    pub name: String,
    /// (node id, x, y) in file order.
    pub nodes: Vec<(i64, f64, f64)>,
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum TsplibError {
    #[error("line {line}: {message}")]
    Syntax { line: usize, message: String },
    #[error("EDGE_WEIGHT_TYPE {0} is not supported (only EUC_2D)")]
    Unsupported(String),
    #[error("DIMENSION is {expected} but NODE_COORD_SECTION has {got} nodes")]
    Dimension { expected: usize, got: usize },
    #[error("no NODE_COORD_SECTION")]
    NoCoordinates,
    #[error("{0}")]
    Problem(#[from] crate::problem::ProblemError),
}

/// Parses a TSPLIB EUC_2D file.
pub fn parse_tsplib(text: &str) -> Result<TspInstance, TsplibError> {
    let mut name = String::new();
    let mut dim = None;
    let mut nodes = Vec::new();
    let mut in_coords = false;
    let mut seen_coords = false;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        let syntax = |message: String| TsplibError::Syntax {
            line: i + 1,
            message,
        };
        if line.is_empty() {
            continue;
        }
        if line == "EOF" {
            break;
        }
        if in_coords {
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.len() == 3 {
                let id = f[0]
                    .parse::<i64>()
                    .map_err(|_| syntax(format!("bad node id {:?}", f[0])))?;
                let x = f[1]
                    .parse::<f64>()
                    .map_err(|_| syntax(format!("bad x {:?}", f[1])))?;
                let y = f[2]
                    .parse::<f64>()
                    .map_err(|_| syntax(format!("bad y {:?}", f[2])))?;
                if !x.is_finite() || !y.is_finite() {
                    return Err(syntax("non-finite coordinate".into()));
                }
                nodes.push((id, x, y));
                continue;
            }
            // Another section starts: coordinates are over.
            in_coords = false;
        }
        if line.starts_with("NODE_COORD_SECTION") {
            in_coords = true;
            seen_coords = true;
            continue;
        }
        if let Some((k, v)) = line.split_once(':') {
            let (k, v) = (k.trim(), v.trim());
            match k {
                "NAME" => name = v.to_string(),
                "DIMENSION" => {
                    dim = Some(
                        v.parse::<usize>()
                            .map_err(|_| syntax(format!("bad DIMENSION {v:?}")))?,
                    )
                }
                "EDGE_WEIGHT_TYPE" if v != "EUC_2D" => {
                    return Err(TsplibError::Unsupported(v.to_string()));
                }
                _ => {}
            }
        }
    }
    if !seen_coords {
        return Err(TsplibError::NoCoordinates);
    }
    if let Some(d) = dim
        && d != nodes.len()
    {
        return Err(TsplibError::Dimension {
            expected: d,
            got: nodes.len(),
        });
    }
    Ok(TspInstance { name, nodes })
}

/// The min-max mTSP instance: `m` identical salesmen, depot = the first node, every other
/// node a target (target ids = node ids). Needs at least one node.
pub fn min_max_mtsp(tsp: &TspInstance, m: usize) -> Result<(Problem, Vec<i64>), TsplibError> {
    let Some(&(_, dx, dy)) = tsp.nodes.first() else {
        return Err(TsplibError::NoCoordinates);
    };
    let targets = &tsp.nodes[1..];
    let dist = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
    let depot_to: Vec<Option<f64>> = targets
        .iter()
        .map(|&(_, x, y)| Some(dist((dx, dy), (x, y))))
        .collect();
    let tt: Vec<Vec<Option<f64>>> = targets
        .iter()
        .map(|&(_, ax, ay)| {
            targets
                .iter()
                .map(|&(_, bx, by)| Some(dist((ax, ay), (bx, by))))
                .collect()
        })
        .collect();
    let uav = UavCosts {
        entry_to_target: depot_to.clone(),
        target_to_exit: depot_to,
        entry_to_exit: Some(0.0),
        target_to_target: tt,
    };
    let uavs = vec![uav; m.max(1)];
    let p = Problem::new(0.0, targets.len(), &uavs)?;
    Ok((p, targets.iter().map(|t| t.0).collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_builds() {
        let text = "NAME : t\nTYPE : TSP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\n\
                    NODE_COORD_SECTION\n1 0 0\n2 3 4\n3 0 1\nEOF\n";
        let t = parse_tsplib(text).unwrap();
        assert_eq!(t.nodes.len(), 3);
        let (p, ids) = min_max_mtsp(&t, 2).unwrap();
        assert_eq!(ids, vec![2, 3]);
        assert_eq!(p.cost(0, 2, 0), 5.0);
        assert_eq!(p.cost(1, 2, 2), 0.0);
        assert!(matches!(
            parse_tsplib("DIMENSION : 4\nNODE_COORD_SECTION\n1 0 0\n"),
            Err(TsplibError::Dimension { .. })
        ));
        assert!(matches!(
            parse_tsplib("EDGE_WEIGHT_TYPE : GEO\n"),
            Err(TsplibError::Unsupported(_))
        ));
        assert!(parse_tsplib("NODE_COORD_SECTION\n1 a 0\n").is_err());
    }
}
