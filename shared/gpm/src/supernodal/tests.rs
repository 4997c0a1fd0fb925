//! The supernodal factorisation against QDLDL's (same order, so the same D up to rounding)
//! and against the matrix itself (residuals of solves), on random quasi-definite matrices
//! with a block-banded pattern like the Newton systems' and dense blocks (wide supernodes).

use super::*;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A dense symmetric matrix [P, Bᵀ; B, −N] (P, N positive definite) permuted randomly, so
/// that its inertia is (np, dim − np); blocks of `band` consecutive unknowns are coupled
/// with their neighbours, sparsely, and a few rows are dense.
fn quasi_definite(seed: u64, blocks: usize, band: usize) -> (Vec<Vec<f64>>, usize) {
    let mut rng = Rng(seed);
    let dim = blocks * band;
    let mut a = vec![vec![0.0; dim]; dim];
    let mut negative = vec![false; dim];
    for (i, n) in negative.iter_mut().enumerate() {
        *n = (i % band) * 3 >= band * 2;
    }
    for i in 0..dim {
        for j in i + 1..(i + 2 * band).min(dim) {
            let both_neg = negative[i] && negative[j];
            if !both_neg && rng.next() < 0.35 {
                let v = rng.next() - 0.5;
                a[i][j] = v;
                a[j][i] = v;
            }
        }
    }
    for i in 0..dim {
        let off: f64 = a[i].iter().map(|v| v.abs()).sum();
        a[i][i] = if negative[i] {
            -1e-3 - rng.next() * 1e-2
        } else {
            off + 0.5 + rng.next()
        };
    }
    // The negative rows see each other only through the positive ones (as the equality
    // rows of a KKT system do), so the matrix is quasi-definite only up to the diagonal
    // above: that is what the factorisation without pivoting has to survive.
    let np = negative.iter().filter(|n| !**n).count();
    (a, np)
}

fn upper_csc(a: &[Vec<f64>]) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let (mut colptr, mut rowval, mut nz) = (vec![0], Vec::new(), Vec::new());
    for c in 0..a.len() {
        for r in 0..=c {
            if a[r][c] != 0.0 || r == c {
                rowval.push(r);
                nz.push(a[r][c]);
            }
        }
        colptr.push(rowval.len());
    }
    (colptr, rowval, nz)
}

/// The largest error of `f`'s solution of (scale·a) y = (scale·a) x against x.
fn solve_error(f: &Supernodal, a: &[Vec<f64>], scale: f64, x: &[f64]) -> f64 {
    let mut b: Vec<f64> = a
        .iter()
        .map(|row| scale * row.iter().zip(x).map(|(p, q)| p * q).sum::<f64>())
        .collect();
    f.solve(&mut b);
    b.iter()
        .zip(x)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

#[test]
fn solves_and_matches_qdldl() {
    let mut widest = 1;
    for seed in 0..12 {
        let (a, np) = quasi_definite(seed, 6 + seed as usize % 5, 9 + seed as usize % 7);
        let dim = a.len();
        let (colptr, rowval, nz) = upper_csc(&a);
        let mut f = Supernodal::new(dim, &colptr, &rowval).expect("pattern");
        for s in 0..f.first.len() - 1 {
            widest = widest.max(f.first[s + 1] - f.first[s]);
        }
        f.factor(&nz, np).expect("right inertia");
        let csc = CscMatrix::new(dim, dim, colptr.clone(), rowval.clone(), nz.clone());
        let settings = QDLDLSettingsBuilder::default()
            .regularize_enable(false)
            .build()
            .unwrap();
        let q = QDLDLFactorisation::new(&csc, Some(settings)).expect("QDLDL");
        assert_eq!(q.positive_inertia(), np, "seed {seed}");
        for (k, (&ours, &theirs)) in f.d().iter().zip(&q.D).enumerate() {
            assert!(
                (ours - theirs).abs() <= 1e-9 * theirs.abs().max(1.0),
                "seed {seed}: D[{k}] {ours} against QDLDL's {theirs}"
            );
        }
        let mut rng = Rng(seed + 100);
        let x: Vec<f64> = (0..dim).map(|_| rng.next() - 0.5).collect();
        let err = solve_error(&f, &a, 1.0, &x);
        assert!(err < 1e-8, "seed {seed}: solution off by {err:.2e}");
    }
    assert!(
        widest >= 4,
        "no supernode wider than {widest}: the block path went untested"
    );
}

#[test]
fn stops_at_the_wrong_inertia() {
    let (a, np) = quasi_definite(7, 8, 12);
    let (colptr, rowval, nz) = upper_csc(&a);
    let mut f = Supernodal::new(a.len(), &colptr, &rowval).unwrap();
    assert_eq!(f.factor(&nz, np - 1), Err(FactorError::Inertia));
    assert_eq!(f.factor(&nz, np + 1), Err(FactorError::Inertia));
    assert_eq!(f.factor(&nz, np), Ok(()));
    let mut zero = nz.clone();
    zero.iter_mut().for_each(|v| *v = 0.0);
    assert_eq!(f.factor(&zero, np), Err(FactorError::Pivot));
}

#[test]
fn refactorises_new_values_on_the_same_pattern() {
    let (a, np) = quasi_definite(3, 7, 10);
    let (colptr, rowval, nz) = upper_csc(&a);
    let mut f = Supernodal::new(a.len(), &colptr, &rowval).unwrap();
    f.factor(&nz, np).unwrap();
    let scaled: Vec<f64> = nz.iter().map(|v| 2.0 * v).collect();
    f.factor(&scaled, np).unwrap();
    let x: Vec<f64> = (0..a.len()).map(|i| (i as f64).sin()).collect();
    let err = solve_error(&f, &a, 2.0, &x);
    assert!(err < 1e-8, "solution off by {err:.2e}");
}
