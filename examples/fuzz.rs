//! A fuzz campaign with the fuzz driver (`fuzz/driver.rs`), in process:
//!
//!     cargo build --release --bin anacomp --example fuzz
//!     target/release/examples/fuzz --cases 1000000 --seed 1 [--start 0] [--timeout 30] [--out /tmp/anacomp-fuzz] [--cli 0.02] [--bin target/release/anacomp] [--kinds random,include,cli]
//!
//! Cases are mutated shipped boards, parts and sheets, random boards of
//! every component kind, random boards split into a part they include,
//! and (`--cli`, the share of cases; 2 % by default) random command lines
//! run through the binary (`--bin`, by default `anacomp` beside the
//! `examples/` directory of this program).
//!
//! Prints the cases, cases per second and the count of every outcome class
//! and finding class; writes the first few cases of each finding class
//! (panics first among them) to `--out`. A watchdog writes a case that runs
//! longer than `--timeout` seconds to `--out/hang-INDEX.txt` and stops the
//! campaign (exit 2): rerun with `--start INDEX+1` to go on past it. Exits 1
//! if anything panicked.
//!
//! A release build has no overflow checks or debug assertions; to have them
//! fire as panics, build with
//! `CARGO_PROFILE_RELEASE_OVERFLOW_CHECKS=true CARGO_PROFILE_RELEASE_DEBUG_ASSERTIONS=true`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

#[path = "../fuzz/driver.rs"]
mod fuzz;

use fuzz::{Fuzzer, Outcome, Summary};

struct Args {
    cases: u64,
    seed: u64,
    start: u64,
    timeout: u64,
    out: PathBuf,
    cli: f64,
    bin: Option<PathBuf>,
    kinds: Vec<&'static str>,
}

fn args() -> Result<Args, String> {
    let mut a = Args {
        cases: 10_000,
        seed: 1,
        start: 0,
        timeout: 30,
        out: PathBuf::from("/tmp/anacomp-fuzz"),
        cli: 0.02,
        bin: None,
        kinds: Vec::new(),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().ok_or(format!("{flag} needs a value"))?;
        let num = || {
            value
                .parse::<u64>()
                .map_err(|e| format!("{flag} {value}: {e}"))
        };
        match flag.as_str() {
            "--cases" => a.cases = num()?,
            "--seed" => a.seed = num()?,
            "--start" => a.start = num()?,
            "--timeout" => a.timeout = num()?,
            "--out" => a.out = PathBuf::from(&value),
            "--bin" => a.bin = Some(PathBuf::from(&value)),
            "--kinds" => {
                const KINDS: [&str; 7] = [
                    "fig3", "airplane", "part", "sheet", "random", "include", "cli",
                ];
                for k in value.split(',') {
                    let known = KINDS.iter().find(|&&n| n == k);
                    a.kinds
                        .push(*known.ok_or(format!("--kinds: no kind `{k}`"))?);
                }
            }
            "--cli" => {
                a.cli = value
                    .parse::<f64>()
                    .ok()
                    .filter(|v| (0.0..=1.0).contains(v))
                    .ok_or(format!("--cli {value}: a share from 0 to 1"))?
            }
            _ => return Err(format!("unknown option {flag}")),
        }
    }
    Ok(a)
}

/// Writes the kept examples of every finding class to `dir`.
fn write_examples(dir: &std::path::Path, summary: &Summary) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    for (k, (class, (n, examples))) in summary.findings.iter().enumerate() {
        let text = format!("{n} cases: {class}\n\n{}", examples.join("\n========\n"));
        let kind = if class.starts_with("panic") {
            "panic"
        } else {
            "finding"
        };
        std::fs::write(dir.join(format!("{kind}-{k:03}.txt")), text)?;
    }
    Ok(())
}

fn main() {
    let a = match args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!(
                "fuzz: {e}\nusage: fuzz --cases N --seed S [--start I] [--timeout SECS] [--out DIR] [--cli SHARE] [--bin ANACOMP] [--kinds K,…]"
            );
            std::process::exit(2);
        }
    };
    let patchboards = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("patchboards");
    let mut fuzzer = Fuzzer::new(&patchboards).expect("the shipped patchboards");
    let bin = a.bin.clone().or_else(|| {
        let exe = std::env::current_exe().ok()?;
        Some(exe.parent()?.parent()?.join("anacomp"))
    });
    match bin.filter(|b| b.is_file()) {
        Some(b) if a.cli > 0.0 => fuzzer = fuzzer.with_binary(&b, a.cli),
        _ if a.cli > 0.0 => eprintln!("fuzz: no anacomp binary (--bin): no command-line cases"),
        _ => {}
    }
    if !a.kinds.is_empty() {
        fuzzer = fuzzer.only(&a.kinds);
    }
    let fuzzer = Arc::new(fuzzer);
    fuzz::quiet_panics();
    let summary = Arc::new(Mutex::new(Summary::default()));
    // The case running now (u64::MAX: none) and since when, for the watchdog.
    let current = Arc::new(AtomicU64::new(u64::MAX));
    let started = Arc::new(Mutex::new(Instant::now()));
    let t0 = Instant::now();
    {
        let (fuzzer, summary, current, started) = (
            fuzzer.clone(),
            summary.clone(),
            current.clone(),
            started.clone(),
        );
        let (seed, timeout, out) = (a.seed, a.timeout, a.out.clone());
        std::thread::spawn(move || {
            loop {
                std::thread::sleep(Duration::from_secs(1));
                let index = current.load(Ordering::Relaxed);
                let since = *started.lock().unwrap();
                if index != u64::MAX && since.elapsed() > Duration::from_secs(timeout) {
                    let case = fuzzer.case(seed, index);
                    let _ = std::fs::create_dir_all(&out);
                    let path = out.join(format!("hang-{index}.txt"));
                    let _ = std::fs::write(&path, case.to_string());
                    eprintln!(
                        "case {index} has run for more than {timeout} s: written to {}; rerun with --start {}",
                        path.display(),
                        index + 1
                    );
                    if let Ok(s) = summary.try_lock() {
                        eprintln!("{}", s.report());
                    }
                    let _ = std::fs::remove_dir_all(fuzzer.scratch_dir());
                    std::process::exit(2);
                }
            }
        });
    }
    for index in a.start..a.start + a.cases {
        let case = fuzzer.case(a.seed, index);
        *started.lock().unwrap() = Instant::now();
        current.store(index, Ordering::Relaxed);
        let verdict = fuzzer.check(&case);
        current.store(u64::MAX, Ordering::Relaxed);
        summary.lock().unwrap().add(&case, &verdict);
        if (index - a.start + 1) % 10_000 == 0 {
            eprintln!(
                "{} cases, {:.0} s",
                index - a.start + 1,
                t0.elapsed().as_secs_f64()
            );
        }
    }
    let elapsed = t0.elapsed().as_secs_f64();
    // The watchdog holds the fuzzer to the end, so it is never dropped.
    let _ = std::fs::remove_dir_all(fuzzer.scratch_dir());
    let summary = summary.lock().unwrap();
    println!(
        "seed {}, cases {}..{}: {:.0} cases/s",
        a.seed,
        a.start,
        a.start + a.cases,
        summary.cases as f64 / elapsed
    );
    print!("{}", summary.report());
    match write_examples(&a.out, &summary) {
        Ok(()) => println!("examples of each finding class in {}", a.out.display()),
        Err(e) => eprintln!("cannot write examples to {}: {e}", a.out.display()),
    }
    if summary.count(Outcome::Panic) > 0 {
        std::process::exit(1);
    }
}
