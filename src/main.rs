//! The `sprawl` binary: parses the command line and reports errors as one line.

use clap::Parser;
use sprawl::cli::{Cli, CliError, Command, export, metrics, run, shot};

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Some(Command::Run(args)) => run(args),
        Some(Command::Shot(args)) => shot(args),
        Some(Command::Bench(args)) => sprawl::bench::bench(args),
        Some(Command::Batch(args)) => sprawl::batch::batch(args),
        Some(Command::Metrics(args)) => metrics(args),
        Some(Command::Export(args)) => export(args),
        None => open_game(&cli),
    };
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

#[cfg(not(feature = "gui"))]
fn open_game(_cli: &Cli) -> Result<(), CliError> {
    Err(CliError::Unsupported(
        "this sprawl was built without the `gui` feature; use `sprawl run` (see `sprawl --help`)"
            .into(),
    ))
}

#[cfg(feature = "gui")]
fn open_game(cli: &Cli) -> Result<(), CliError> {
    sprawl::game::run_game(
        &cli.level,
        cli.quit_after_secs,
        cli.screenshot_on_quit.clone(),
    )?;
    Ok(())
}
