//! `anacomp man`: every command the program has gets its page, each page
//! names its command's flags, and the program's page refers only to pages
//! that are written.

use assert_cmd::Command;

fn anacomp() -> Command {
    Command::cargo_bin("anacomp").unwrap()
}

/// The commands and their long flags, from `anacomp --help` and `anacomp
/// COMMAND --help` (clap's own text, not the pages).
fn commands_and_flags() -> Vec<(String, Vec<String>)> {
    let help = anacomp().arg("--help").output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout).into_owned();
    let commands: Vec<String> = help
        .split("Commands:")
        .nth(1)
        .expect("a list of commands")
        .split("Options:")
        .next()
        .unwrap()
        .lines()
        // A command's line starts at column 2; its wrapped text further in.
        .filter_map(|l| l.strip_prefix("  ").filter(|r| !r.starts_with(' ')))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect();
    commands
        .into_iter()
        .map(|c| {
            let out = anacomp().args([&c, "--help"]).output().unwrap();
            let text = String::from_utf8_lossy(&out.stdout).into_owned();
            let flags = text
                .split_whitespace()
                .filter_map(|w| w.strip_prefix("--"))
                .map(|w| w.trim_end_matches([',', '.', ')', '>']).to_string())
                .filter(|w| {
                    !w.is_empty() && w.chars().all(|ch| ch.is_ascii_lowercase() || ch == '-')
                })
                .filter(|w| !["help", "version"].contains(&w.as_str()))
                .collect();
            (c, flags)
        })
        .collect()
}

#[test]
fn man_writes_a_page_per_command_naming_its_flags() {
    let dir = tempfile::tempdir().unwrap();
    anacomp()
        .args(["man", "--out"])
        .arg(dir.path())
        .assert()
        .success();
    let main = std::fs::read_to_string(dir.path().join("anacomp.1")).unwrap();
    let commands = commands_and_flags();
    assert!(commands.len() >= 13, "{commands:?}");
    for (c, flags) in &commands {
        let page = std::fs::read_to_string(dir.path().join(format!("anacomp-{c}.1")))
            .unwrap_or_else(|e| panic!("anacomp-{c}.1: {e}"));
        assert!(page.contains(&format!(".TH anacomp-{c} 1")), "{c}: {page}");
        for f in flags {
            // roff escapes the dashes of a flag: \-\-max\-time.
            let roff = format!("\\-\\-{}", f.replace('-', "\\-"));
            assert!(page.contains(&roff), "anacomp-{c}.1 lacks --{f}");
        }
        // The program's page refers to this one, which exists.
        assert!(
            main.contains(&format!("anacomp\\-{c}(1)")),
            "anacomp.1 does not name {c}"
        );
    }
    // And to no page that was not written.
    let mut count = 0;
    for part in main.split("anacomp\\-").skip(1) {
        if let Some((name, _)) = part.split_once("(1)") {
            count += 1;
            assert!(
                dir.path().join(format!("anacomp-{name}.1")).exists(),
                "anacomp.1 refers to anacomp-{name}(1), which was not written"
            );
        }
    }
    assert_eq!(count, commands.len());
    // One page printed: the same text as the one written.
    let run = anacomp().args(["man", "run"]).output().unwrap();
    assert_eq!(
        run.stdout,
        std::fs::read(dir.path().join("anacomp-run.1")).unwrap()
    );
    anacomp().args(["man", "nothing"]).assert().code(2);
}
