//! The forensic search with its timings: each flight condition alone and
//! both together, the top hypotheses of each.
//!
//!     cargo run --release --example forensics

use std::time::Instant;

use anacomp::machine::board::{load_board, load_sheet};
use anacomp::paper::Condition;
use anacomp::paper::forensics::{self, Case};

fn main() -> Result<(), String> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("patchboards");
    let board = load_board(&dir.join("airplane.ron")).map_err(|e| e.to_string())?;
    let cruise = load_sheet(&dir.join("cruise.ron")).map_err(|e| e.to_string())?;
    let landing = load_sheet(&dir.join("landing.ron")).map_err(|e| e.to_string())?;
    let case = |condition, sheet| Case {
        condition,
        board: &board,
        sheet,
    };
    let cases = [
        case(Condition::Cruise, &cruise),
        case(Condition::Landing, &landing),
    ];
    for scope in [&cases[..1], &cases[1..], &cases[..]] {
        let t = Instant::now();
        let s = forensics::search(scope, anacomp::paper::NUMBERS).map_err(|e| e.to_string())?;
        let names: Vec<&str> = s.conditions.iter().map(|c| c.key()).collect();
        println!(
            "{}: {} rows, misfit as stated {:.2}; {} hypotheses in {:.2} s wall",
            names.join(" + "),
            s.rows.len(),
            s.stated_misfit,
            s.ranked.len(),
            t.elapsed().as_secs_f64()
        );
        for f in s.ranked.iter().take(5) {
            println!(
                "  {:<50} misfit {:.2}{}{}",
                f.label(),
                f.misfit,
                if f.at_bound {
                    " (factor at a bound)"
                } else {
                    ""
                },
                if f.interpolated { "" } else { " (compiled)" }
            );
        }
        println!(
            "  leave-one-out keeps the winner in {} of {}",
            s.robust(),
            s.rows.len()
        );
        if !s.inert.is_empty() {
            println!("  move no row: {:?}", s.inert);
        }
    }
    Ok(())
}
