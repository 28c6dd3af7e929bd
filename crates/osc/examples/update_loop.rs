//! Runs OSC updates in a loop on a perturbed standing state, for profilers that count
//! instructions (load-independent): `valgrind --tool=callgrind target/release/examples/update_loop 500`.

use dynamics::{Cassie, Data};
use nalgebra::Vector3;
use osc::cassie_objectives::{index, running_objectives};
use osc::{Osc, OscInput, OscSettings, Reference, Stance};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(1000);
    let cassie = Cassie::shipped()?;
    let mut osc = Osc::new(&cassie, OscSettings::default(), running_objectives(&cassie)?)?;
    let mut data = Data::new(&cassie.model);
    let q = cassie.keyframe("stand").ok_or("no stand keyframe")?.to_vec();
    let v: Vec<f64> = (0..22).map(|k| 0.3 * ((k as f64) * 0.7).sin()).collect();
    let mut refs = vec![Reference::default(); index::COUNT];
    refs[index::PELVIS_LEFT_STANCE].y = Vector3::new(0.0, -0.1, 0.9);
    refs[index::LEFT_FOOT].y = Vector3::new(0.05, 0.12, -0.8);
    refs[index::RIGHT_FOOT].y = Vector3::new(0.05, -0.12, -0.8);
    let mut iters = 0;
    for k in 0..n {
        let (mode, stance) = if k % 2 == 0 { (0, Stance::Left) } else { (1, Stance::Flight) };
        let input = OscInput { q: &q, v: &v, mode, stance, references: &refs, alpha: 0.5, impact_foot: Some(1), dt: 1e-3 };
        iters += osc.update(&cassie, &mut data, &input).iterations;
    }
    println!("{n} updates, {:.1} iterations on average", iters as f64 / n as f64);
    Ok(())
}
