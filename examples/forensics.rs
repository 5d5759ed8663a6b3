//! The forensic search with its timings: each flight condition alone and
//! both together, the top of each hypothesis class with its in-sample and
//! cross-validated misfits and parameter count, and the stacked winner.
//!
//!     cargo run --release --example forensics

use std::time::Instant;

use anacomp::machine::board::{load_board, load_sheet};
use anacomp::paper::Condition;
use anacomp::paper::forensics::class::Class;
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
    let all = Instant::now();
    for scope in [&cases[..1], &cases[1..], &cases[..]] {
        let t = Instant::now();
        let s = forensics::search(scope, anacomp::paper::NUMBERS).map_err(|e| e.to_string())?;
        let names: Vec<&str> = s.conditions.iter().map(|c| c.key()).collect();
        println!(
            "{}: {} rows, misfit as stated {:.3}; {} single changes in {:.3} s wall",
            names.join(" + "),
            s.rows.len(),
            s.stated_misfit,
            s.singles.len(),
            t.elapsed().as_secs_f64()
        );
        for class in Class::ALL {
            if let Some(h) = s.singles.iter().find(|h| h.changes[0].class == class) {
                println!(
                    "  {:<52} {:<60} misfit {:.3}  CV {:.3}  params {}{}",
                    class.name(),
                    h.label(),
                    h.misfit,
                    h.cv,
                    h.parameters(),
                    if h.at_bound { " (at a bound)" } else { "" }
                );
            }
        }
        for (i, st) in s.stack.steps.iter().enumerate() {
            println!(
                "  step {}: {} — misfit {:.3}, own CV {:.3}, step CV {:.3}, params {}, {} tried, {}",
                i + 1,
                st.hypothesis.label(),
                st.hypothesis.misfit,
                st.hypothesis.cv,
                st.cv,
                st.hypothesis.parameters(),
                st.tried,
                if st.kept { "kept" } else { "rejected" }
            );
        }
    }
    println!("search total {:.3} s wall", all.elapsed().as_secs_f64());
    Ok(())
}
