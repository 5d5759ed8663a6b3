//! `anacomp reproduce`: McClean (1960) re-run on the emulated machine. The
//! Fig. 3 check, every sweep of Secs. 3.3 and 4.2, the transients, both
//! optimisations, the linear cross-checks, the spectra beyond the paper, a
//! table of every number the paper reports beside the emulator's, and a
//! search for the single machine setting that best explains the paper's
//! numbers. Produces Markdown and charts; the CLI writes them.
//!
//! One builder per section, each in its own module, each given the data
//! it needs and returning its [`Section`]; [`reproduce`] runs them in order.

pub mod fig3;
mod flight;
pub mod imperfections;
pub mod linear;
mod maps;
mod numbers;
pub mod optimisation;
mod spectra;
mod sweeps;
pub mod turbulence;

use std::fmt::Write;
use std::path::Path;

use crate::analysis::check::NotJudged;
use crate::analysis::linear::LinearError;
use crate::machine::board::{self, LoadedBoard, LoadedSheet};
use crate::machine::diagnostics::{Problem, Problems};
use crate::machine::engine;
use crate::paper;
use crate::paper::forensics::ForensicsError;
use crate::present::render::Chart;
use crate::present::{Quantity, show};
use crate::study::gusts::GustError;
use crate::study::turbulence::TurbulenceError;
use crate::study::{SearchError, Study, StudyError};

use flight::{Condition, Sweeps};

/// The report and its charts.
pub struct Reproduction {
    /// `report.md`.
    pub markdown: String,
    /// Where the time went: `(part, seconds, board runs)`.
    pub timing: Vec<(String, f64, u64)>,
    /// `(file stem, chart)` of every figure the report links.
    pub charts: Vec<(String, Chart)>,
    /// `(file stem, PNG)` of the figures rendered already (the maps).
    pub images: Vec<(String, Vec<u8>)>,
}

/// One part of the report: its Markdown and the charts it links.
pub struct Section {
    /// The Markdown, ending in a blank line.
    pub markdown: String,
    /// `(file stem, chart)` of each chart it links.
    pub charts: Vec<(String, Chart)>,
}

impl Section {
    /// A section of text alone.
    pub fn text(markdown: String) -> Self {
        Self {
            markdown,
            charts: Vec::new(),
        }
    }
}

/// Why the reproduction stopped: the board, sheet, study or check that
/// failed, as that layer says it.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A shipped board or sheet cannot be read or parsed.
    #[error(transparent)]
    Load(#[from] Problem),
    /// A board does not compile with its sheet and setting.
    #[error(transparent)]
    Compile(#[from] Problems),
    /// A study of a flight condition cannot be set up.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// A sheet gives no search ranges.
    #[error(transparent)]
    Search(#[from] SearchError),
    /// The linear analysis refuses a board.
    #[error(transparent)]
    Linear(#[from] LinearError),
    /// The forensic search fails.
    #[error(transparent)]
    Forensics(#[from] ForensicsError),
    /// The turbulence runs fail.
    #[error(transparent)]
    Turbulence(#[from] TurbulenceError),
    /// The ramp-gust study fails.
    #[error(transparent)]
    Gusts(#[from] GustError),
    /// The three methods of a check cannot be compared (the setting's
    /// label).
    #[error("{label}: {error}")]
    NotJudged {
        /// The board and gains checked.
        label: String,
        /// Why not.
        error: NotJudged,
    },
    /// A map's chart cannot be rendered.
    #[error(transparent)]
    Render(#[from] crate::present::render::RenderError),
    /// A flight condition without a sheet (its title).
    #[error("{0}: no sheet")]
    NoSheet(String),
}

/// The shipped boards and sheets the report reads.
pub(crate) struct Boards {
    fig3: LoadedBoard,
    airplane: LoadedBoard,
    cruise: LoadedSheet,
    landing: LoadedSheet,
    /// Fig. 3's sheet: its pots as shipped.
    as_shipped: LoadedSheet,
}

impl Boards {
    fn load(patchboards: &Path) -> Result<Self, ReportError> {
        let load_b = |n: &str| board::load_board(&patchboards.join(n));
        let load_s = |n: &str| board::load_sheet(&patchboards.join(n));
        Ok(Self {
            fig3: load_b("fig3_etkin.ron")?,
            airplane: load_b("airplane.ron")?,
            cruise: load_s("cruise.ron")?,
            landing: load_s("landing.ron")?,
            as_shipped: board::parse_sheet(
                "PotSheet(title: \"as shipped\")",
                &patchboards.join("fig3_etkin.ron"),
            )?,
        })
    }
}

/// The report as it grows: its Markdown, its charts and the time each
/// part took.
struct Report {
    markdown: String,
    charts: Vec<(String, Chart)>,
    images: Vec<(String, Vec<u8>)>,
    clock: Clock,
}

impl Report {
    fn add(&mut self, section: Section) {
        self.markdown += &section.markdown;
        self.charts.extend(section.charts);
    }
}

/// Runs the whole reproduction from the boards in `patchboards`.
pub fn reproduce(patchboards: &Path) -> Result<Reproduction, ReportError> {
    let boards = Boards::load(patchboards)?;
    let mut report = Report {
        markdown: String::new(),
        charts: Vec::new(),
        images: Vec::new(),
        clock: Clock::new(),
    };
    report.add(Section::text(introduction()));
    let fig3 = fig3::Fig3::run(&boards.fig3)?;
    report.add(fig3::section(&fig3));
    report.clock.lap("Fig. 3 run and check");
    let conditions = [
        Condition {
            key: "cruise",
            title: "Cruise (Sec. 3.3)",
            study: Study::new(&boards.airplane, Some(&boards.cruise), None)?,
            best: paper::CRUISE_BEST,
            sweeps: sweeps::CRUISE_SWEEPS,
        },
        Condition {
            key: "landing",
            title: "Landing approach (Sec. 4.2)",
            study: Study::new(&boards.airplane, Some(&boards.landing), None)?,
            best: paper::LANDING_BEST,
            sweeps: sweeps::LANDING_SWEEPS,
        },
    ];
    for (number, cond) in (2..).zip(&conditions) {
        flight_sections(&mut report, number, cond)?;
    }
    let [cruise, landing] = &conditions;
    let stated = numbers::stated(&boards)?;
    report.add(numbers::section(4, &stated));
    report.clock.lap("the paper's numbers (machine runs)");
    // The imperfection study (section 8) is run first: the forensic
    // section's conclusion discusses it.
    let studies = imperfections::run(&[cruise, landing])?;
    report.clock.lap("imperfection study");
    report.add(numbers::forensics(5, &boards, &stated, &studies)?);
    report.clock.lap("forensic search");
    let checks = linear::checks(&fig3.check, &[cruise, landing])?;
    report.add(linear::section(6, &checks)?);
    report.add(spectra::section(7, &checks[1..], cruise)?);
    report.clock.lap("linear checks and spectra");
    report.add(imperfections::report(8, &studies));
    report.add(turbulence::section(9, patchboards)?);
    report.clock.lap("Etkin's theorem on the machine");
    report.add(gusts(10, patchboards)?);
    report.clock.lap("discrete ramp gusts");
    Ok(Reproduction {
        markdown: report.markdown,
        charts: report.charts,
        images: report.images,
        timing: report.clock.laps,
    })
}

/// A flight condition's section `number`: its sweeps, its transients and
/// its optimisation, each timed.
fn flight_sections(
    report: &mut Report,
    number: usize,
    cond: &Condition,
) -> Result<(), ReportError> {
    let sweeps = Sweeps::run(cond)?;
    report
        .clock
        .lap(&format!("{}: sweeps and their optima", cond.key));
    report.add(flight::sweeps_section(number, cond, &sweeps));
    let (markdown, image) = maps::section(cond)?;
    report.markdown += &markdown;
    report.images.push(image);
    report.clock.lap(&format!(
        "{}: K1–K3 map ({} runs)",
        cond.key,
        maps::POINTS * maps::POINTS
    ));
    report.add(flight::transients(cond)?);
    report
        .clock
        .lap(&format!("{}: table rows and transients", cond.key));
    report.add(flight::optimisation(cond)?);
    report.clock.lap(&format!("{}: optimisation", cond.key));
    Ok(())
}

/// The report's title and what it is.
fn introduction() -> String {
    "# McClean (1960) re-run on the emulated analogue computer\n\n\
     Generated by `anacomp reproduce` (the default of `cargo run --release`) from `patchboards/`. \
     Every number below comes from a run of the patchboards on the emulated machine unless it says otherwise; \
     \"paper\" values are R. McClean, *The optimization of an autopilot for an airplane subjected to random \
     atmospheric turbulence*, UTIA 1960, as re-derived in the problem sheet.\n\n"
        .into()
}

/// The section `number` on discrete ramp gusts (the RAE paper).
fn gusts(number: usize, patchboards: &Path) -> Result<Section, ReportError> {
    let mut md = String::new();
    let _ = writeln!(md, "## {number}. Discrete ramp gusts (the RAE paper)\n");
    let _ = writeln!(
        md,
        "The RAE paper computes the peak responses to ramp gusts of 0–300 ft, the gust velocity rising linearly to a held maximum. `airplane_ramp.ron` patches that gust from a time base and a limiter in place of the exponential generator; each ramp length is one run, peaks per unit gust velocity.\n"
    );
    let gusts = crate::study::gusts::study(patchboards, &crate::study::gusts::rae_lengths())?;
    let _ = writeln!(md, "{}", crate::present::gusts::table(&gusts));
    let _ = writeln!(
        md,
        "![Response to discrete ramp gusts: peak per unit gust velocity against ramp length](gusts.png)\n"
    );
    Ok(Section {
        markdown: md,
        charts: vec![("gusts".into(), crate::present::gusts::chart(&gusts))],
    })
}

/// Wall time and board runs per part of the reproduction.
struct Clock {
    start: std::time::Instant,
    runs: u64,
    laps: Vec<(String, f64, u64)>,
}

impl Clock {
    fn new() -> Self {
        Self {
            start: std::time::Instant::now(),
            runs: engine::runs_so_far(),
            laps: Vec::new(),
        }
    }

    fn lap(&mut self, part: &str) {
        let now = engine::runs_so_far();
        self.laps.push((
            part.to_string(),
            self.start.elapsed().as_secs_f64(),
            now - self.runs,
        ));
        self.start = std::time::Instant::now();
        self.runs = now;
    }
}

/// The report with its footer: the computation's `summary` line and the
/// table of where the time went, each part's wall time to three
/// significant digits.
pub fn with_footer(repro: &Reproduction, summary: &str) -> String {
    let mut report = format!(
        "{}\n---\n\n*Computation: {summary} (PNG rendering not included).*\n\n| part | wall s | board runs |\n|---|---|---|\n",
        repro.markdown
    );
    for (part, secs, n) in &repro.timing {
        let _ = writeln!(
            report,
            "| {part} | {} | {n} |",
            show(*secs, Quantity::Coarse)
        );
    }
    report
}

/// Tallies what a reproduction cost: runs made and threads used.
pub fn summary(runs: u64, seconds: f64, threads: usize) -> String {
    format!(
        "{runs} board runs in {} s wall on {threads} thread(s)",
        show(seconds, Quantity::Coarse)
    )
}
