//! `anacomp scope BOARD [--pots SHEET] [--set …] [--pot …]`: the live scope
//! in repetitive operation, drawn with ratatui on crossterm. The scope's
//! state, keys and every string shown are
//! [`anacomp::console::scope::Scope`]'s (over the console's session); this
//! file only reads keys (or a `--script`), draws the [`View`] and keeps the
//! terminal sane: raw mode and the alternate screen are left, the screen
//! cleared and the cursor shown on every exit path (quit, Ctrl-C, an
//! error, through a guard; SIGTERM and SIGHUP, caught by `signal-hook` and
//! ending the loop at the next frame through the same guard; a panic,
//! through ratatui's hook). A resize clears the screen and redraws it
//! whole, so no residue of the old size stays. The legend is drawn under
//! the plot area, never over a trace. `--headless WxH` draws into
//! ratatui's test backend and prints the last frame as text on exit.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;
use ratatui::Frame;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{
    Axis, Block, Borders, Cell, Chart, Clear, Dataset, GraphType, List, ListItem, ListState,
    Paragraph, Row, Table, Wrap,
};

use anacomp::console::scope::{Flow, Key, Scope, View};
use anacomp::console::session::Session;

use super::args::{SettingArgs, parse_assignment, parse_macsecs};
use super::common::UsageError;

/// The arguments of `anacomp scope`.
#[derive(Args, Debug)]
pub struct ScopeArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    setting: SettingArgs,
    /// Set one pot, e.g. --pot P1=0.1250 (repeatable; applied last).
    #[arg(long = "pot", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pot: Vec<(String, f64)>,
    /// Run each window for this many macsecs (default: until the meters
    /// settle, as `anacomp run` does; a board with no meters, its length).
    #[arg(long, value_name = "MACSECS", value_parser = parse_macsecs)]
    window: Option<f64>,
    /// Directory for snapshots and the default pot sheet name.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Keys to feed, one a line: a key name (Up, Down, Left, Right, Tab,
    /// BackTab, Enter, Esc, Backspace, PageUp, PageDown, Space, Ctrl-C) or
    /// one character, `:COMMAND` (typed and entered), `type TEXT`, or
    /// `wait N` (N runs); `#` comments.
    #[arg(long, value_name = "FILE")]
    script: Option<PathBuf>,
    /// Draw into a WIDTHxHEIGHT text screen instead of a terminal, one
    /// frame per run, and print the last frame on exit.
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    headless: Option<(u16, u16)>,
}

/// One step of a script.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Step {
    /// A key.
    Key(Key),
    /// This many runs with no key.
    Wait(u64),
}

/// The frame period on a terminal: at most this many runs a second are
/// drawn (the machine waits for keys between them).
const FRAME: Duration = Duration::from_millis(33);

/// Runs the scope until `q`, Ctrl-C, `:quit` or the script's end
/// (headless).
pub fn scope(args: &ScopeArgs) -> Result<ExitCode> {
    super::common::check_out(&args.out)?;
    let steps = match &args.script {
        Some(path) => read_script(path)?,
        None => Vec::new(),
    };
    if args.headless.is_none() && !std::io::stdout().is_terminal() {
        return Err(UsageError(
            "anacomp scope draws on a terminal and stdout is not one: run it in a terminal, or give --headless WIDTHxHEIGHT (with --script FILE) to print the screen as text".into(),
        )
        .into());
    }
    let session = Session::open(&args.board, args.setting.pots.as_deref(), &args.out)
        .map_err(anyhow::Error::msg)?
        .with_setting(&args.setting.set, &args.pot)
        .map_err(|e| UsageError(e.to_string()))?;
    let mut scope = Scope::new(session, args.window);
    match args.headless {
        Some((w, h)) => headless(&mut scope, (w, h), &steps),
        None => on_terminal(&mut scope, &steps),
    }
}

/// `WIDTHxHEIGHT`, each 1…1000.
fn parse_size(s: &str) -> Result<(u16, u16), String> {
    let bad = || format!("`{s}` is not a screen size: give WIDTHxHEIGHT, e.g. 80x24");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u16, u16) = (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
    if !(20..=1000).contains(&w) || !(8..=1000).contains(&h) {
        return Err(format!(
            "{w}x{h}: the screen must be 20 to 1000 columns and 8 to 1000 rows"
        ));
    }
    Ok((w, h))
}

/// The steps of a script file.
fn read_script(path: &std::path::Path) -> Result<Vec<Step>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the script {}", path.display()))?;
    let mut steps = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        let typed = |t: &str, steps: &mut Vec<Step>| {
            steps.extend(t.chars().map(|c| Step::Key(Key::Char(c))));
        };
        if line.is_empty() || line.starts_with('#') {
            continue;
        } else if let Some(cmd) = line.strip_prefix(':') {
            typed(":", &mut steps);
            typed(cmd, &mut steps);
            steps.push(Step::Key(Key::Enter));
        } else if let Some(text) = line.strip_prefix("type ") {
            typed(text, &mut steps);
        } else if let Some(n) = line.strip_prefix("wait ") {
            let n = n.trim().parse().map_err(|_| {
                anyhow::anyhow!(
                    "{}:{}: `wait N` takes a whole number of runs",
                    path.display(),
                    i + 1
                )
            })?;
            steps.push(Step::Wait(n));
        } else {
            let key = Key::parse(line).ok_or_else(|| {
                anyhow::anyhow!(
                    "{}:{}: `{line}` is not a key (a key name such as Up or Enter, one character, `:COMMAND`, `type TEXT` or `wait N`)",
                    path.display(),
                    i + 1
                )
            })?;
            steps.push(Step::Key(key));
        }
    }
    Ok(steps)
}

/// Headless: a run and a frame first, then the script (a frame per run of
/// a `wait`), then the last frame printed.
fn headless(scope: &mut Scope, (w, h): (u16, u16), steps: &[Step]) -> Result<ExitCode> {
    let mut terminal = Terminal::new(TestBackend::new(w, h))?;
    scope.step();
    terminal.draw(|f| draw(f, &scope.view()))?;
    'script: for step in steps {
        match *step {
            Step::Key(k) => {
                if scope.key(k) == Flow::Quit {
                    break 'script;
                }
                terminal.draw(|f| draw(f, &scope.view()))?;
            }
            Step::Wait(n) => {
                for _ in 0..n {
                    scope.step();
                    terminal.draw(|f| draw(f, &scope.view()))?;
                }
            }
        }
    }
    println!("{}", screen_text(terminal.backend()));
    Ok(ExitCode::SUCCESS)
}

/// The test backend's screen, one line per row, trailing blanks dropped.
fn screen_text(backend: &TestBackend) -> String {
    let buffer = backend.buffer();
    let area = buffer.area;
    let mut out = Vec::new();
    for y in area.top()..area.bottom() {
        let mut line = String::new();
        for x in area.left()..area.right() {
            line += buffer[(x, y)].symbol();
        }
        out.push(line.trim_end().to_string());
    }
    out.join("\n")
}

/// Clears the screen, then leaves raw mode and the alternate screen (which
/// shows the cursor again) when dropped: on quit, on Ctrl-C, on SIGTERM or
/// SIGHUP and on any error returned through `?`. Unwinding from a panic it
/// does nothing: ratatui's hook restored the terminal before the message
/// was printed, and leaving the alternate screen again would put the
/// cursor back over that message.
struct Restore;

impl Drop for Restore {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            use ratatui::crossterm::{cursor, execute, terminal};
            // A terminal that keeps the alternate screen's cells (or has
            // none) shows no residue of the last frame.
            let _ = execute!(
                std::io::stdout(),
                terminal::Clear(terminal::ClearType::All),
                cursor::MoveTo(0, 0)
            );
            ratatui::restore();
            let _ = execute!(std::io::stdout(), cursor::Show);
        }
    }
}

/// SIGTERM and SIGHUP, caught: the number of the last one that came (0:
/// none), which ends the loop at the next frame through [`Restore`].
fn catch_signals() -> Result<Arc<AtomicUsize>> {
    use signal_hook::consts::{SIGHUP, SIGTERM};
    let caught = Arc::new(AtomicUsize::new(0));
    for signal in [SIGTERM, SIGHUP] {
        signal_hook::flag::register_usize(signal, Arc::clone(&caught), signal as usize)
            .context("cannot catch SIGTERM and SIGHUP")?;
    }
    Ok(caught)
}

/// On a terminal: runs as fast as the frame period allows, reading keys
/// (and the script's steps, one per frame) between runs without blocking.
fn on_terminal(scope: &mut Scope, steps: &[Step]) -> Result<ExitCode> {
    // Caught before the terminal is set up, so a signal never finds it
    // half restored.
    let caught = catch_signals()?;
    // try_init installs a panic hook that restores the terminal first.
    let mut terminal = ratatui::try_init().context("cannot set up the terminal")?;
    let _restore = Restore;
    let mut script = steps.iter().copied();
    let mut waiting = 0u64;
    let (mut counted, mut since) = (0u64, Instant::now());
    loop {
        let started = Instant::now();
        let signal = caught.load(Ordering::Relaxed);
        if signal != 0 {
            // As a shell reports a process ended by the signal: 128 + N.
            return Ok(ExitCode::from(128 + signal as u8));
        }
        while event::poll(Duration::ZERO)? {
            let e = event::read()?;
            if matches!(e, Event::Resize(..)) {
                // Forget the old frame: the next draw paints every cell.
                terminal.autoresize()?;
                terminal.clear()?;
            } else if pressed(scope, e) == Flow::Quit {
                return Ok(ExitCode::SUCCESS);
            }
        }
        if waiting > 0 {
            waiting -= 1;
        } else {
            match script.next() {
                Some(Step::Key(k)) if scope.key(k) == Flow::Quit => return Ok(ExitCode::SUCCESS),
                Some(Step::Wait(n)) => waiting = n,
                _ => {}
            }
        }
        if scope.step() {
            counted += 1;
        }
        if since.elapsed() >= Duration::from_secs(1) {
            scope.set_rate(counted as f64 / since.elapsed().as_secs_f64());
            (counted, since) = (0, Instant::now());
        }
        terminal.draw(|f| draw(f, &scope.view()))?;
        let left = FRAME.saturating_sub(started.elapsed());
        // Wait out the frame, waking at once for a key.
        event::poll(left)?;
    }
}

/// Hands a terminal event to the scope.
fn pressed(scope: &mut Scope, event: Event) -> Flow {
    match event {
        Event::Key(k) if k.kind != KeyEventKind::Release => match key_of(k) {
            Some(key) => scope.key(key),
            None => Flow::Go,
        },
        _ => Flow::Go,
    }
}

/// A crossterm key as the scope's.
fn key_of(k: KeyEvent) -> Option<Key> {
    if k.modifiers.contains(KeyModifiers::CONTROL) {
        return matches!(k.code, KeyCode::Char('c') | KeyCode::Char('d')).then_some(Key::Interrupt);
    }
    Some(match k.code {
        KeyCode::Char(c) => Key::Char(c),
        KeyCode::Enter => Key::Enter,
        KeyCode::Esc => Key::Esc,
        KeyCode::Backspace => Key::Backspace,
        KeyCode::Tab => Key::Tab,
        KeyCode::BackTab => Key::BackTab,
        KeyCode::Up => Key::Up,
        KeyCode::Down => Key::Down,
        KeyCode::Left => Key::Left,
        KeyCode::Right => Key::Right,
        KeyCode::PageUp => Key::PageUp,
        KeyCode::PageDown => Key::PageDown,
        _ => return None,
    })
}

/// The colours of the channels, in recorder order.
const COLOURS: [Color; 6] = [
    Color::Yellow,
    Color::Cyan,
    Color::Green,
    Color::Magenta,
    Color::LightBlue,
    Color::LightRed,
];

/// Draws the whole screen: title, traces and knobs, meters, lamps, the
/// bottom line, and any overlay.
fn draw(f: &mut Frame, view: &View) {
    let meters_height = view.meters.0.len() as u16 + 3;
    let lamp_lines = lamp_lines(view, f.area().width);
    let [title, main, meters, lamps, line] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(6),
        Constraint::Length(meters_height),
        Constraint::Length(lamp_lines),
        Constraint::Length(1),
    ])
    .areas(f.area());
    let knobs_width = (f.area().width / 3).clamp(18, 34);
    let [chart, knobs] =
        Layout::horizontal([Constraint::Min(20), Constraint::Length(knobs_width)]).areas(main);
    let bold = Style::default().add_modifier(Modifier::BOLD);
    f.render_widget(
        Paragraph::new(Span::styled(view.title.as_str(), bold)),
        title,
    );
    draw_traces(f, chart, view);
    draw_knobs(f, knobs, view);
    draw_meters(f, meters, view);
    draw_lamps(f, lamps, view);
    let style = if view.line.1 {
        Style::default().fg(Color::Red)
    } else {
        Style::default()
    };
    f.render_widget(
        Paragraph::new(Span::styled(view.line.0.as_str(), style)),
        line,
    );
    if let Some(text) = &view.overlay {
        draw_overlay(f, text);
    }
}

/// The trace panel: rails, the ghost dim, then each channel in its colour.
fn draw_traces(f: &mut Frame, area: Rect, view: &View) {
    let t = &view.traces;
    let rails = [
        [(t.x.0, t.rail), (t.x.1, t.rail)],
        [(t.x.0, -t.rail), (t.x.1, -t.rail)],
    ];
    let line = |data, style| {
        Dataset::default()
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(style)
            .data(data)
    };
    // The rails, where the panel reaches them.
    let mut sets: Vec<Dataset> = rails
        .iter()
        .filter(|_| t.rail <= t.y.1)
        .map(|r| line(&r[..], Style::default().fg(Color::Red)))
        .collect();
    sets.extend(
        t.ghost
            .iter()
            .map(|s| line(&s.points, Style::default().fg(Color::DarkGray))),
    );
    // The legend goes on the panel's bottom border, outside the plot area,
    // so it hides no trace.
    let mut legend = vec![Span::raw(" ")];
    for (i, s) in t.series.iter().enumerate() {
        let style = Style::default().fg(COLOURS[i % COLOURS.len()]);
        sets.push(line(&s.points, style));
        legend.push(Span::styled(format!("━ {} ", s.name), style));
    }
    if !t.ghost.is_empty() {
        legend.push(Span::styled(
            "━ kept ",
            Style::default().fg(Color::DarkGray),
        ));
    }
    let chart = Chart::new(sets)
        .block(
            Block::default()
                .borders(Borders::ALL)
                .title(t.title.as_str())
                .title_bottom(Line::from(legend)),
        )
        .x_axis(axis(&t.x, &t.x_labels))
        .y_axis(axis(&t.y, &t.y_labels))
        .legend_position(None);
    f.render_widget(chart, area);
}

/// An axis: its range, name and labels.
fn axis<'a>((lo, hi, name): &'a (f64, f64, String), labels: &'a [String]) -> Axis<'a> {
    Axis::default()
        .title(name.as_str())
        .bounds([*lo, *hi])
        .labels(
            labels
                .iter()
                .map(|l| Span::raw(l.as_str()))
                .collect::<Vec<_>>(),
        )
}

/// The knobs panel, the selected one highlighted and kept in view.
fn draw_knobs(f: &mut Frame, area: Rect, view: &View) {
    let (rows, selected) = &view.knobs;
    let items: Vec<ListItem> = rows
        .iter()
        .map(|k| {
            let text = format!("{:<6} {:>10} {}", k.name, k.value, k.unit);
            ListItem::new(text.trim_end().to_string())
        })
        .collect();
    let list = List::new(items)
        .block(
            Block::default()
                .borders(Borders::ALL)
                .title("pots, parameters"),
        )
        .highlight_style(Style::default().add_modifier(Modifier::REVERSED))
        .highlight_symbol("▶");
    let mut state = ListState::default().with_selected((!rows.is_empty()).then_some(*selected));
    f.render_stateful_widget(list, area, &mut state);
}

/// The meters table under the status.
fn draw_meters(f: &mut Frame, area: Rect, view: &View) {
    let (rows, change) = &view.meters;
    let header = Row::new(vec![
        Cell::from("meter"),
        Cell::from("reading V"),
        Cell::from("value"),
        Cell::from("unit"),
        Cell::from(change.as_str()),
    ])
    .style(Style::default().add_modifier(Modifier::BOLD));
    let body = rows.iter().map(|m| {
        Row::new(vec![
            m.name.clone(),
            m.reading.clone(),
            m.value.clone(),
            m.unit.clone(),
            m.change.clone(),
        ])
    });
    let (status, valid) = &view.status;
    let colour = if *valid { Color::Green } else { Color::Red };
    let title = Line::from(vec![
        Span::raw("meters — "),
        Span::styled(status.as_str(), Style::default().fg(colour)),
    ]);
    let table = Table::new(
        body,
        [
            Constraint::Length(6),
            Constraint::Length(13),
            Constraint::Length(14),
            Constraint::Length(16),
            Constraint::Min(8),
        ],
    )
    .header(header)
    .block(Block::default().borders(Borders::ALL).title(title));
    f.render_widget(table, area);
}

/// The text of one lamp: `○ NAME`, or `● NAME τ` lit.
fn lamp_text(name: &str, lit: Option<&String>) -> String {
    match lit {
        Some(at) => format!("● {name} {at}  "),
        None => format!("○ {name}  "),
    }
}

/// The rows the lamps take at `width` columns (at least one, at most 4).
fn lamp_lines(view: &View, width: u16) -> u16 {
    let chars: usize = view
        .lamps
        .iter()
        .map(|l| lamp_text(&l.name, l.lit.as_ref()).chars().count())
        .sum::<usize>()
        + "overload ".len();
    (chars.div_ceil(width.max(1) as usize) as u16).clamp(1, 4)
}

/// The overload lamps, one per amplifier, lit red with their first
/// overload's time.
fn draw_lamps(f: &mut Frame, area: Rect, view: &View) {
    let mut spans = vec![Span::raw("overload ")];
    for l in &view.lamps {
        let style = match l.lit {
            Some(_) => Style::default().fg(Color::Red).add_modifier(Modifier::BOLD),
            None => Style::default().fg(Color::DarkGray),
        };
        spans.push(Span::styled(lamp_text(&l.name, l.lit.as_ref()), style));
    }
    f.render_widget(
        Paragraph::new(Line::from(spans)).wrap(Wrap { trim: false }),
        area,
    );
}

/// Help or a long reply over the panels.
fn draw_overlay(f: &mut Frame, text: &str) {
    let area = f.area();
    let inner = Rect {
        x: area.x + 2,
        y: area.y + 1,
        width: area.width.saturating_sub(4),
        height: area.height.saturating_sub(2),
    };
    f.render_widget(Clear, inner);
    let block = Block::default()
        .borders(Borders::ALL)
        .title("any key closes this");
    f.render_widget(
        Paragraph::new(text).block(block).wrap(Wrap { trim: false }),
        inner,
    );
}
