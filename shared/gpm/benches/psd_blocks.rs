//! The SQP's per-node Hessian blocks projected onto the PSD cone (`uavmp_gpm::eigen`):
//! 20,000 random symmetric 12 × 12 blocks (the aircraft leg's 11 node variables and t_f),
//! fixed seed, µs per block and a checksum. `cargo bench -p uavmp-gpm --bench psd_blocks`.

use std::time::Instant;

fn main() {
    let n = 12;
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let blocks: Vec<Vec<f64>> = (0..20_000)
        .map(|_| {
            let mut a = vec![0.0; n * n];
            for i in 0..n {
                for j in i..n {
                    let v = rnd();
                    a[i * n + j] = v;
                    a[j * n + i] = v;
                }
            }
            a
        })
        .collect();
    let t = Instant::now();
    let mut sum = 0.0;
    for b in &blocks {
        let mut h = b.clone();
        uavmp_gpm::eigen::project_psd(&mut h, n, 1e-8, true);
        sum += h[0];
    }
    println!(
        "{} blocks {n}×{n}: {:.2} µs each (checksum {sum:.6})",
        blocks.len(),
        t.elapsed().as_secs_f64() * 1e6 / blocks.len() as f64
    );
}
