//! Commands of the binary kept in files of their own: the operator's
//! console, `run --watch`, and
//! `run`'s output names and `--compare`.

pub mod compare;
pub mod console;
pub mod watch;
