//! The commands of the binary, one file each: the argument struct and the
//! body of `run`, `show`, `sweep`, `transient`, `optimize`, `check`,
//! `reproduce`, `turbulence`, `gusts`, `console`, `scope`, `scale`,
//! `bode` and `diagram`; `run --watch` in `watch`, `run`'s output names and `--compare` in `compare`,
//! the manual pages in `man`, the default output names of every command in
//! `names`. Shared: `args` (argument groups and
//! value parsers), `common` (exit codes, `UsageError`, the `out!` macros,
//! loading, compiling, output checks, `write_png`) and `progress` (the
//! spinner and bar). Results are formatted by the library
//! ([`anacomp::present::readout`], [`anacomp::present::record`], the study modules), the
//! `--json` views by [`anacomp::present::json`] (the commands serialise them); these
//! files only parse, call and print.

pub mod args;
pub mod common;
pub mod progress;

pub mod bode;
pub mod check;
pub mod compare;
pub mod console;
pub mod diagram;
pub mod gusts;
pub mod man;
pub mod names;
pub mod optimize;
pub mod reproduce;
pub mod run;
pub mod scale;
pub mod scope;
pub mod show;
pub mod sweep;
pub mod transient;
pub mod turbulence;
pub mod watch;
