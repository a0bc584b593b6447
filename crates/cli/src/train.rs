//! `bridgerecon-cli train …`: the training code is torch (py/python/bridgerecon); this
//! subcommand runs it in the project's Python environment so users meet one CLI.

use anyhow::Context;
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    disable_help_flag = true,
    long_about = "Trains, evaluates and exports the networks (torch, in the project's Python environment). \
Everything after `train` is passed to `python -m bridgerecon.cli`, e.g.\n\n  \
bridgerecon-cli train train --config py/configs/cpu.toml --out runs/cpu --bundle models/default\n  \
bridgerecon-cli train evaluate --model models/default\n  \
bridgerecon-cli train --help"
)]
pub struct TrainArgs {
    /// Arguments for `python -m bridgerecon.cli` (train | evaluate | train-box | bundle | export …).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<String>,
}

/// The Python of `$VIRTUAL_ENV`, else of a `.venv` above the current folder or the binary.
fn python() -> Option<PathBuf> {
    if let Some(v) = std::env::var_os("VIRTUAL_ENV") {
        let p = PathBuf::from(v).join("bin/python");
        if p.is_file() {
            return Some(p);
        }
    }
    let roots = [std::env::current_dir().ok(), std::env::current_exe().ok()];
    roots
        .iter()
        .flatten()
        .flat_map(|r| {
            r.ancestors()
                .map(|a| a.join(".venv/bin/python"))
                .collect::<Vec<_>>()
        })
        .find(|p| p.is_file())
}

pub fn run(a: TrainArgs) -> anyhow::Result<()> {
    let py = python().context(
        "no Python environment with bridgerecon: run ./scripts/setup-env.sh (it creates .venv/) or activate one",
    )?;
    let status = std::process::Command::new(&py)
        .args(["-m", "bridgerecon.cli"])
        .args(if a.args.is_empty() {
            vec!["--help".to_string()]
        } else {
            a.args.clone()
        })
        .status()
        .with_context(|| format!("running {} -m bridgerecon.cli", py.display()))?;
    anyhow::ensure!(status.success(), "bridgerecon.cli exited with {status}");
    Ok(())
}
