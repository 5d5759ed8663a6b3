//! Progress on stderr while long work runs (indicatif), only on a
//! terminal: a spinner with a message, or a bar counting runs.

/// A spinner with a message on stderr while long work runs (only on a
/// terminal; nothing otherwise).
pub fn spinner(message: &str) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_message(message.to_string());
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    bar
}

/// A bar of `len` runs on stderr for long work (20 runs or more, only on a
/// terminal; hidden otherwise).
pub fn progress(len: u64) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if len < 20 || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs ({eta} left)")
    {
        bar.set_style(style);
    }
    bar
}
