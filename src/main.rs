//! The `anacomp` command line: the commands, dispatch and exit codes. Each
//! command's arguments and body are in `src/cli/` (one file per command);
//! no numerics live here, and results are formatted by the library.
//!
//! Exit codes, as README documents them: 0 good; 1 bad input in a file (a
//! board or sheet with a problem, a file that cannot be read or written);
//! 2 bad command line (clap's own errors and every
//! [`cli::common::UsageError`]: a value that is not finite or out of range,
//! a setting the board refuses, an output name or directory that cannot be
//! used); 3 a run overloaded, diverged or did not settle; 4 `check` failed.
//! Every command-line value is checked where it enters, and output names
//! and directories before any work starts.

use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};

mod cli;

use cli::common::{EXIT_USAGE, UsageError, is_broken_pipe};

/// A virtual 1960 analogue computer: patch a board, set the pots, run it,
/// read the integral-square meters.
#[derive(Parser, Debug)]
#[command(name = "anacomp", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a board until its meters settle (a board with no meters, or driven
    /// by a noise generator, for its full length); print readings, write
    /// traces.
    Run(cli::run::RunArgs),
    /// Print a board as an operator's setting sheet.
    Show(cli::show::ShowArgs),
    /// Sweep one parameter: mean squares against the gain (CSV and PNG).
    Sweep(cli::sweep::SweepArgs),
    /// Overlay the transient responses for several values of one parameter.
    Transient(cli::transient::TransientArgs),
    /// Optimise K1–K4: the paper's seven-step procedure and Nelder–Mead.
    Optimize(cli::optimize::OptimizeArgs),
    /// Check every meter: RK4 against Lyapunov and the frequency domain.
    Check(cli::check::CheckArgs),
    /// Re-run McClean (1960) and write out/report.md with its figures (the
    /// default when no command is given).
    Reproduce(cli::reproduce::ReproduceArgs),
    /// Etkin's theorem by experiment: many long random-turbulence runs of a
    /// noise-driven board, each mean square with its 95 % interval beside
    /// the exact value and the exponential-gust board's integral square.
    Turbulence(cli::turbulence::TurbulenceArgs),
    /// Discrete ramp gusts (RAE paper): peak n, q and η against ramp length
    /// 0–300 ft, unalleviated and at the paper's best gains, both flight
    /// conditions; a table and a PNG like the RAE paper's Fig. 8.
    Gusts(cli::gusts::GustsArgs),
    /// An interactive session at the machine: set pots and parameters, run,
    /// compare runs, sweep, save a pot sheet (commands from stdin when it is
    /// not a terminal).
    Console(cli::console::ConsoleArgs),
    /// The live scope: the board rerun from IC continuously (repetitive
    /// operation), traces, pots, meters and overload lamps on a full
    /// terminal screen; turn a pot and watch the trace move.
    Scope(cli::scope::ScopeArgs),
    /// Rescale a pot sheet as an operator did after an overload: new scale
    /// factors, pots and meter pots so every amplifier peaks inside
    /// ±reference, the physical results unchanged; writes a new sheet.
    Scale(cli::scale::ScaleArgs),
    /// Draw the patch as a diagram in the notation of the paper's Figs.
    /// 6–9: amplifiers as triangles with their input gains, integrators
    /// with their IC, pots as circles with their settings, every wire from
    /// jack to jack, laid out by the signal flow (SVG and PNG).
    Diagram(cli::diagram::DiagramArgs),
    /// Frequency response between two jacks of a linear board: gain and
    /// phase against frequency (text, CSV and PNG).
    Bode(cli::bode::BodeArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish,
    /// powershell) to stdout.
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff) of anacomp, or of one command, to
    /// stdout; or write every command's page into a directory (--out).
    Man(cli::man::ManArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Run(args)) if args.watch => cli::watch::watch(&args),
        Some(Command::Run(args)) => cli::run::run(&args),
        Some(Command::Show(args)) => cli::show::show(&args),
        Some(Command::Sweep(args)) => cli::sweep::sweep(&args),
        Some(Command::Transient(args)) => cli::transient::transient(&args),
        Some(Command::Optimize(args)) => cli::optimize::optimize(&args),
        Some(Command::Check(args)) => cli::check::check(&args),
        Some(Command::Reproduce(args)) => cli::reproduce::reproduce(&args),
        Some(Command::Turbulence(args)) => cli::turbulence::turbulence(&args),
        Some(Command::Gusts(args)) => cli::gusts::gusts(&args),
        Some(Command::Console(args)) => cli::console::console(&args),
        Some(Command::Scope(args)) => cli::scope::scope(&args),
        Some(Command::Scale(args)) => cli::scale::scale(&args),
        Some(Command::Bode(args)) => cli::bode::bode(&args),
        Some(Command::Diagram(args)) => cli::diagram::diagram(&args),
        Some(Command::Completions { shell }) => {
            let mut cmd = Cli::command();
            clap_complete::generate(shell, &mut cmd, "anacomp", &mut std::io::stdout());
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Man(args)) => cli::man::man(&args, Cli::command()),
        None => cli::reproduce::reproduce(&cli::reproduce::ReproduceArgs::default_command()),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            if is_broken_pipe(&e) {
                return ExitCode::SUCCESS;
            }
            eprintln!("error: {e:#}");
            if e.chain().any(|c| c.is::<UsageError>()) {
                ExitCode::from(EXIT_USAGE)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
