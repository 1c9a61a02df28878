//! Rebuild `configs/walking_energy.yaml`, the walking-energy table of the mode switch, from
//! the scripted climb: `cargo run --release --example walking_table [-- OUT]`.
use cricket_env::locomotion::climb::build_walking_table;

/// The rises (h_t) of the table: the paper's four and the half steps between them.
const RISES_HT: [f64; 8] = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0];

fn main() {
    let dir = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../configs"));
    let out = std::env::args()
        .nth(1)
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| dir.join("walking_energy.yaml"));
    match build_walking_table(&dir, &RISES_HT, 20) {
        Ok(t) => {
            for p in &t.points {
                println!("{:>4} h_t  E_W = {:8.1} J/m", p.rise_ht, p.energy_j_per_m);
            }
            if let Err(e) = t.save(&out) {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
            println!("wrote {}", out.display());
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
