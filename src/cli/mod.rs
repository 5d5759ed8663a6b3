//! Commands of the binary kept in files of their own: the operator's
//! console, `run --watch`,
//! `run`'s output names and `--compare`, and `scale`.

pub mod compare;
pub mod console;
pub mod scale;
pub mod watch;
