//! Commands of the binary kept in files of their own: `run`'s output
//! names and `--compare`.

pub mod compare;
