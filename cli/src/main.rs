//! `mokey`: Mokey's work headless (SPEC §11). Exit status 0 on success, 2 on
//! bad input with a one-line error naming the file and the place.

/// The system allocator with large blocks on huge pages (see `alloc/`).
#[global_allocator]
static ALLOCATOR: mokey_alloc::HugePages = mokey_alloc::HugePages;

/// `println!` that ignores a closed stdout (`mokey info … | head`), where
/// `println!` would panic.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

/// `print!` likewise.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout().lock(), $($arg)*);
    }};
}

mod args;
mod commands;
mod experiments;
mod input;
mod limits;
mod plot;
mod progress;
mod warnings;

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;

use crate::args::{Cli, Command};
use crate::commands::{batch, channels, convert, extract, info, recover, similar, sweep};
use crate::input::InputError;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            // One line: the file, the place, what was expected.
            let text = format!("{error:#}").replace('\n', " ");
            eprintln!("mokey: error: {text}");
            if error.downcast_ref::<InputError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Info { file, json, read } => info::run(&file, json, read),
        Command::Extract {
            file,
            knobs,
            output,
            recovered_trc,
            keyframes_trc,
            per_channel,
            share_keys,
            fill_gaps,
            json,
            mode,
            read,
            limits,
        } => {
            let outputs = extract::Outputs {
                keys: output.as_deref(),
                recovered_trc: recovered_trc.as_deref(),
                keyframes_trc: keyframes_trc.as_deref(),
                fill_gaps,
                gltf: None,
            };
            let limits = limits.limits()?;
            if per_channel {
                let knobs = (&knobs, share_keys);
                channels::extract(&file, knobs, &outputs, json, &mode, read, limits)
            } else {
                extract::run(&file, &knobs, &outputs, json, &mode, read, limits)
            }
        }
        Command::Export {
            file,
            out,
            knobs,
            per_channel: true,
            share_keys,
            storage,
            json,
            mode,
            read,
            limits,
        } => channels::export(
            &file,
            (&out, &storage),
            (&knobs, share_keys),
            json,
            &mode,
            read,
            limits.limits()?,
        ),
        Command::Export {
            file,
            out,
            knobs,
            per_channel: false,
            share_keys: _,
            storage,
            json,
            mode,
            read,
            limits,
        } => extract::run(
            &file,
            &knobs,
            &extract::Outputs {
                keys: None,
                recovered_trc: None,
                keyframes_trc: None,
                fill_gaps: false,
                gltf: Some((&out, storage)),
            },
            json,
            &mode,
            read,
            limits.limits()?,
        ),
        Command::Batch {
            paths,
            knobs,
            csv,
            out_dir,
            jobs,
            json,
            mode,
            mut read,
            limits,
        } => {
            // The files are what runs in parallel: each is read on one
            // thread unless asked otherwise.
            read.threads.get_or_insert(1);
            batch::run(&batch::Batch {
                paths: &paths,
                request: knobs.request()?,
                csv: &csv,
                out_dir: out_dir.as_deref(),
                jobs: jobs.and_then(|j| usize::try_from(j).ok()),
                json,
                mode: &mode,
                read,
                limits: limits.limits()?,
            })
        }
        Command::Recover {
            keys,
            output,
            fill_gaps,
            limits,
        } => recover::run(&keys, &output, fill_gaps, limits.limits()?),
        Command::Report {
            out,
            fixtures,
            quick,
        } => {
            let grid = if quick {
                experiments::Grid::Quick
            } else {
                experiments::Grid::Full
            };
            let page = experiments::run(&fixtures, &out, grid)?;
            outln!("{}", page.display());
            Ok(())
        }
        Command::Index {
            paths,
            output,
            json,
            mode,
            read,
        } => similar::index(&paths, &output, json, &mode, read),
        Command::Similar {
            file,
            index,
            top,
            json,
            mode,
            read,
        } => similar::similar(&file, &index, top, json, &mode, read),
        Command::Sweep {
            file,
            algorithms,
            rates,
            recovery,
            csv,
            svg,
            json,
            mode,
            read,
        } => sweep::run(
            &file,
            &algorithms,
            &rates,
            &recovery,
            csv.as_deref(),
            svg.as_deref(),
            json,
            &mode,
            read,
        ),
        Command::Convert {
            input,
            output,
            decimals,
            read,
        } => convert::run(&input, &output, decimals, read),
    }
}
