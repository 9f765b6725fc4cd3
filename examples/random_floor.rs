//! Prints a random floor as a `/v1/floor/codesign` body: `random_floor SEED [NEED]`, in the
//! 8-loop shape of mathematics section 13 (the SCIP script solves the same instances).

#[path = "../benches/support/random_floor.rs"]
mod random_floor;

fn main() {
    let mut args = std::env::args().skip(1);
    let seed: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(1);
    let need: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(0.5);
    let floor = random_floor::random_floor(random_floor::EIGHT_LOOPS, seed, need);
    println!("{}", serde_json::to_string_pretty(&floor).expect("JSON"));
}
