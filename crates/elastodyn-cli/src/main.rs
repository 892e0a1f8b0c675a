//! The `elastodyn` command-line tool: argument parsing, progress and formatting over the
//! library. Nothing numeric lives here.

mod args;
mod bench;
mod bench_dynamics;
mod bench_peers;
mod box_map;
mod budget_cmd;
mod cache_cmd;
mod commands;
mod dynamics_cmd;
mod machine_args;
mod map_cmd;
mod map_run;
mod maps;
mod plots;
mod pose_cmd;
mod reduce_cmd;
mod report;
mod targets;
mod trimule_cmd;
mod trimule_defaults;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // Ctrl-C / SIGTERM: no half-written temporary file is left behind (the targets keep their
    // previous content); exit status 130 as a shell reports an interrupt.
    let _ = ctrlc::set_handler(|| {
        elastodyn::io::output::remove_temporaries();
        eprintln!("interrupted: temporary output files removed");
        std::process::exit(130);
    });
    match commands::run(commands::Cli::parse()) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {}", error_text(&err));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, `outer: inner: …`, each cause once: a cause whose text
/// is already part of what is printed (a library error that quotes its source, a context that
/// repeats the message) is skipped.
fn error_text(err: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        let text = text.trim();
        if text.is_empty() || out.contains(text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(text);
    }
    out
}
