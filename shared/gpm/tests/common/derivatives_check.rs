// Shared by tests/derivatives.rs and tests/aircraft.rs (included, not a test crate of its own).
use uavmp_gpm::OcpProblem;
use uavmp_gpm::transcription::Transcription;

pub fn check_jacobian<P: OcpProblem>(tr: &Transcription<P>, z: &[f64]) -> Result<(), String> {
    let res = tr.residuals(z);
    let n_eq = res.eq.len();
    let rows = n_eq + res.path.len();
    let mut dense = vec![0.0; rows * z.len()];
    for (r, c, v) in tr.constraint_jacobian(z) {
        dense[r * z.len() + c] += v;
    }
    for c in 0..z.len() {
        let h = 1e-6 * z[c].abs().max(1.0);
        let mut zp = z.to_vec();
        zp[c] += h;
        let rp = tr.residuals(&zp);
        zp[c] -= 2.0 * h;
        let rm = tr.residuals(&zp);
        let fd = |r: usize| {
            if r < n_eq {
                (rp.eq[r] - rm.eq[r]) / (2.0 * h)
            } else {
                (rp.path[r - n_eq] - rm.path[r - n_eq]) / (2.0 * h)
            }
        };
        for r in 0..rows {
            let (a, b) = (dense[r * z.len() + c], fd(r));
            if (a - b).abs() > 1e-6 * (1.0 + b.abs()) {
                return Err(format!("row {r} col {c}: exact {a} fd {b}"));
            }
        }
    }
    Ok(())
}


/// The per-node Lagrangian Hessian (before convexification) against central differences of
/// the node Lagrangian's gradient, with arbitrary multipliers.
pub fn check_node_hessian<P: OcpProblem>(tr: &Transcription<P>, z: &[f64]) -> Result<(), String> {
    let (n, m, np) = (tr.lay.n, tr.lay.m, tr.n_path);
    let nz = n + m;
    let mu: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
    let zeta: Vec<f64> = (0..np).map(|i| 0.5 + 0.2 * i as f64).collect();
    let all: Vec<usize> = (0..nz).collect();
    for node in [0usize, tr.lay.nodes.len() - 1] {
        let (j, _) = tr.lay.nodes[node];
        let half = 0.5 * tr.lay.frac[j];
        let t = z[tr.lay.t];
        let lin = tr.node_lin_cols(tr.node_z(z, node), &all);
        let h = tr.node_hessian(z, node, &lin, &mu, &zeta);
        let bv = &tr.block_vars;
        let nb = bv.len() + 1;
        // Gradient over (x, u) of ℓ = −half·t·μᵀf − ζᵀg.
        let grad = |zk: &[f64], t: f64| -> Vec<f64> {
            let l = tr.node_lin_cols(zk, &all);
            (0..nz)
                .map(|c| {
                    let mut s = 0.0;
                    for i in 0..n {
                        s -= half * t * mu[i] * l.jf[i * nz + c];
                    }
                    for i in 0..np {
                        s -= zeta[i] * l.jg[i * nz + c];
                    }
                    s
                })
                .collect()
        };
        let zk = tr.node_z(z, node).to_vec();
        for (pa, &a) in bv.iter().enumerate() {
            let hh = 1e-6 * zk[a].abs().max(1.0);
            let mut zp = zk.clone();
            zp[a] += hh;
            let gp = grad(&zp, t);
            zp[a] -= 2.0 * hh;
            let gm = grad(&zp, t);
            for (pb, &b) in bv.iter().enumerate() {
                let fd = (gp[b] - gm[b]) / (2.0 * hh);
                let ex = h[pa * nb + pb];
                if (fd - ex).abs() > 1e-5 * (1.0 + fd.abs()) {
                    return Err(format!("node {node} H[{a}][{b}] exact {ex} fd {fd}"));
                }
            }
        }
        // The t_f row: ∂/∂t of the gradient.
        let ht = 1e-6 * t.abs().max(1.0);
        let gp = grad(&zk, t + ht);
        let gm = grad(&zk, t - ht);
        for (pb, &b) in bv.iter().enumerate() {
            let fd = (gp[b] - gm[b]) / (2.0 * ht);
            let ex = h[(nb - 1) * nb + pb];
            if (fd - ex).abs() > 1e-5 * (1.0 + fd.abs()) {
                return Err(format!("node {node} H[t][{b}] exact {ex} fd {fd}"));
            }
        }
    }
    Ok(())
}
