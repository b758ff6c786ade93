//! Every command in the README and `docs/` still runs as written: each `cargo run --bin NAME -- ...` names a
//! binary of this crate, a subcommand it has and flags it takes; each `--example` and script exists.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The markdown files whose code blocks are checked.
fn pages() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut pages = vec![root.join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/ exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    pages.extend(docs);
    for readme in ["configs", "datasets", "checkpoints", "bench"] {
        pages.push(root.join(readme).join("README.md"));
    }
    pages
}

/// The shell lines of a page's ```sh code blocks, comments and continuations joined.
fn shell_lines(text: &str) -> Vec<String> {
    let mut lines = Vec::new();
    let mut in_shell = false;
    let mut pending = String::new();
    for line in text.lines() {
        let trimmed = line.trim();
        if let Some(fence) = trimmed.strip_prefix("```") {
            in_shell = !in_shell && matches!(fence, "sh" | "bash" | "shell" | "console");
            continue;
        }
        if !in_shell {
            continue;
        }
        let code = trimmed.split(" #").next().unwrap_or("").trim();
        if code.starts_with('#') || code.is_empty() {
            continue;
        }
        match code.strip_suffix('\\') {
            Some(head) => pending.push_str(head),
            None => {
                pending.push_str(code);
                lines.push(std::mem::take(&mut pending));
            }
        }
    }
    lines
}

/// A binary's help text, for `args` (empty, or one subcommand).
fn help(binary: &str, args: &[&str]) -> Option<String> {
    let exe = match binary {
        "train" => env!("CARGO_BIN_EXE_train"),
        "eval" => env!("CARGO_BIN_EXE_eval"),
        "dataset" => env!("CARGO_BIN_EXE_dataset"),
        "generate" => env!("CARGO_BIN_EXE_generate"),
        "bench" => env!("CARGO_BIN_EXE_bench"),
        "rl" => env!("CARGO_BIN_EXE_rl"),
        "decompose" => env!("CARGO_BIN_EXE_decompose"),
        _ => return None,
    };
    let out = Command::new(exe).args(args).arg("--help").output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The problems of one `cargo run ...` line, none when it runs as written.
fn check_cargo_run(line: &str) -> Vec<String> {
    let words: Vec<&str> = line.split_whitespace().collect();
    let after = |flag: &str| {
        words
            .iter()
            .position(|w| *w == flag)
            .and_then(|i| words.get(i + 1).copied())
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    if let Some(example) = after("--example") {
        let file = root.join("examples").join(format!("{example}.rs"));
        return if file.exists() {
            Vec::new()
        } else {
            vec![format!("no example {}", file.display())]
        };
    }
    let Some(binary) = after("--bin") else {
        return vec!["a `cargo run` that names no --bin or --example".into()];
    };
    let Some(top) = help(binary, &[]) else {
        return vec![format!("no binary `{binary}`")];
    };
    let args: Vec<&str> = match words.iter().position(|w| *w == "--") {
        Some(i) => words[i + 1..].to_vec(),
        None => Vec::new(),
    };
    // A first word that the binary lists as a command is its subcommand.
    let mut helps = vec![top.clone()];
    if let Some(first) = args.first().filter(|a| !a.starts_with('-'))
        && top.contains("Commands:")
    {
        match help(binary, &[first]) {
            Some(sub) => helps.push(sub),
            None => return vec![format!("`{binary}` has no command `{first}`")],
        }
    }
    args.iter()
        .filter(|a| a.starts_with("--"))
        .map(|a| a.split('=').next().unwrap_or(a))
        .filter(|flag| {
            !helps.iter().any(|h| {
                h.split(|c: char| c.is_whitespace() || c == ',' || c == '[' || c == ']')
                    .any(|w| w == *flag)
            })
        })
        .map(|flag| format!("`{binary}` takes no {flag}"))
        .collect()
}

/// The problems of one `python SCRIPT ...` line: the script exists and mentions each flag it is given.
fn check_python(line: &str) -> Vec<String> {
    let words: Vec<&str> = line.split_whitespace().collect();
    let Some(script) = words.iter().find(|w| w.ends_with(".py")) else {
        return Vec::new();
    };
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(script);
    let Ok(source) = std::fs::read_to_string(&path) else {
        return vec![format!("no script {}", path.display())];
    };
    words
        .iter()
        .filter(|w| w.starts_with("--"))
        .filter(|flag| !source.contains(&format!("\"{flag}\"")))
        .map(|flag| format!("{script} takes no {flag}"))
        .collect()
}

#[test]
fn every_documented_command_names_what_exists() {
    let mut problems = Vec::new();
    let mut checked = 0;
    for page in pages() {
        let text =
            std::fs::read_to_string(&page).unwrap_or_else(|e| panic!("{}: {e}", page.display()));
        for line in shell_lines(&text) {
            let found = if line.starts_with("cargo run") {
                check_cargo_run(&line)
            } else if line.starts_with("python") {
                check_python(&line)
            } else {
                continue;
            };
            checked += 1;
            problems.extend(
                found
                    .into_iter()
                    .map(|p| format!("{}: {line}\n  {p}", page.display())),
            );
        }
    }
    assert!(
        checked >= 20,
        "only {checked} commands found: is the parser reading the pages?"
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_check_catches_a_flag_that_does_not_exist() {
    assert!(check_cargo_run("cargo run --release --bin train -- --stage dvae").is_empty());
    assert_eq!(
        check_cargo_run("cargo run --release --bin train -- --no-such-flag"),
        vec!["`train` takes no --no-such-flag".to_string()]
    );
    assert!(!check_cargo_run("cargo run --release --bin dataset -- no-such-command x").is_empty());
    assert!(!check_cargo_run("cargo run --release --bin nonexistent").is_empty());
}

#[test]
fn readme_is_a_front_page() {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(
        lines <= 250,
        "README.md has {lines} lines; details belong in docs/"
    );
    assert!(
        readme.starts_with("# artigraph\n\n```sh\ncargo run --release --bin train"),
        "the README opens with the two commands"
    );
    let ci =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(".ci/run")).unwrap();
    assert!(
        ci.contains("cargo test --release\n"),
        ".ci/run runs the README's test command"
    );
}
