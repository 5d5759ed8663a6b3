//! The one integration-test binary: reference solutions, the machine's
//! conventions, rejections of bad boards, and the command line.

mod airplane;
mod cli;
mod compare;
mod console;
mod conventions;
mod exact;
mod exit_codes;
mod fig3;
mod gusts;
mod helpers;
mod imperfections;
mod json;
mod linear;
mod multiplier;
mod numeric_inputs;
mod optimize;
mod presentation;
mod profile;
mod properties;
mod rejections;
mod robustness;
mod shaping;
mod switching;
mod turbulence;
mod watch;
