//! Recomputes Table 5 and Figures 11–12 of the random study (or the hard-leg study's tables)
//! from the `samples.csv` in DIR — of a finished run or of one still in progress:
//! `cargo run --release -p uavmp-experiments --example tables -- DIR`.

fn main() {
    let Some(dir) = std::env::args().nth(1).map(std::path::PathBuf::from) else {
        eprintln!("usage: tables DIR (the --out folder of `uavmp experiment random`)");
        std::process::exit(2);
    };
    let samples = match uavmp_experiments::read_samples(&dir.join("samples.csv")) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{}: {e}", dir.display());
            std::process::exit(2);
        }
    };
    let classes: Vec<&str> = uavmp_paths::classes::LegClass::ALL
        .map(|c| c.name())
        .into_iter()
        .chain(uavmp_paths::hard::HardKind::ALL.map(|k| k.name()))
        .collect();
    match uavmp_experiments::write_tables(&dir, &samples, &classes) {
        Ok(files) => {
            println!("{} samples", samples.len());
            for f in files {
                println!("{}", f.display());
            }
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}
