//! The one integration-test binary: reference solutions, the machine's
//! conventions, rejections of bad boards, and the command line.

mod airplane;
mod bode;
mod chart_items;
mod charts;
mod cli;
mod compare;
mod console;
mod conventions;
mod diagram;
mod exact;
// The fuzz driver lives outside the library (it serves `examples/fuzz.rs`
// and `fuzz/` too); the tests run a seeded slice of it.
mod exit_codes;
mod fig3;
mod forensic_classes;
mod forensics;
#[allow(dead_code)]
#[path = "../../fuzz/driver.rs"]
mod fuzz_driver;
mod gusts;
mod helpers;
mod hints;
mod hostile;
mod imperfections;
mod json;
mod layers;
mod linear;
mod man_pages;
mod maps;
mod measures;
mod multiplier;
mod numbers;
mod numeric_inputs;
mod open_amplifier;
mod optimize;
mod outcome;
mod output_names;
mod paper;
mod parameters;
mod pot_sweeps;
mod presentation;
mod profile;
mod properties;
mod provenance;
mod rejections;
mod report_tables;
mod robustness;
mod scale;
mod scope;
mod shaping;
mod speed;
mod step_advice;
mod stepping;
mod switching;
mod tape;
mod turbulence;
mod units;
mod vacuous_checks;
mod watch;
mod xy;
