//! The imperfection study: the ideal row is the exact solution, and each
//! knob moves the numbers as its closed-form size says it can.

use anacomp::analysis::linear::{LinearModel, exact_physical};
use anacomp::machine::board;
use anacomp::study::imperfections::{self, QUANTITIES};

use crate::helpers::{airplane, assert_rel, root};

#[test]
fn the_study_starts_from_the_exact_ideal_machine_and_pot_digits_barely_matter() {
    let b = board::load_board(&root().join("patchboards/airplane.ron")).unwrap();
    let s = board::load_sheet(&root().join("patchboards/cruise.ron")).unwrap();
    let best = [0.44, 0.40, 250.0, 0.0];
    let st = imperfections::study(&b, &s, best, 1).unwrap();
    // The ideal ∫n² at K = 0 is the Lyapunov value of the same board.
    let p = airplane("cruise", [0.0; 4]);
    let exact = exact_physical(&p, &LinearModel::extract(&p).unwrap()).unwrap();
    assert_rel(st.ideal[0].unwrap(), exact[0], 1e-6, QUANTITIES[0]);
    // Four-digit pots move a reduction by far less than a point.
    let digits = st.rows.iter().find(|r| r.knob == "pot digits").unwrap();
    assert!((digits.values[3].unwrap() - st.ideal[3].unwrap()).abs() < 0.1);
    for r in &st.rows {
        eprintln!("{:18} {:?}", r.knob, r.values);
    }
    eprintln!("{:18} {:?}", "ideal", st.ideal);
    assert!(st.largest_on_reduction().is_some());
}
