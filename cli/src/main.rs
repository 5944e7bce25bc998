//! `mokey`: Mokey's work headless (SPEC §11). Exit status 0 on success, 2 on
//! bad input with a one-line error naming the file and the place.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context as _, Result};
use clap::{Args, Parser, Subcommand};
use mokey_core::{Format, LoadOptions, Loaded, Location, Warning};
use serde::Serialize;
use serde_json::{Map, Value, json};

#[derive(Parser, Debug)]
#[command(
    name = "mokey",
    version,
    about = "Key frames from motion capture, and back."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// What a file holds: frames, markers, rate, units, gaps, the skeleton tree, warnings.
    Info {
        file: PathBuf,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Read any input format and write it as TRC (OpenSim reads it).
    Convert {
        input: PathBuf,
        output: PathBuf,
        /// Digits after the decimal point (default: the shortest exact text).
        #[arg(long)]
        decimals: Option<usize>,
        #[command(flatten)]
        read: ReadArgs,
    },
}

#[derive(Args, Debug, Clone, Copy)]
struct ReadArgs {
    /// Treat samples written as exactly (0, 0, 0) as missing markers.
    #[arg(long)]
    zeros_missing: bool,
}

impl ReadArgs {
    fn options(self) -> LoadOptions {
        LoadOptions {
            trc: mokey_core::trc::ReadOptions {
                zeros_are_missing: self.zeros_missing,
            },
        }
    }
}

/// An error in the input (exit 2), as opposed to a failure of the machine.
#[derive(Debug)]
struct InputError(String);

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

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
        Command::Info { file, json, read } => info(&file, json, read),
        Command::Convert {
            input,
            output,
            decimals,
            read,
        } => convert(&input, &output, decimals, read),
    }
}

/// Reads a file (and its `.hierarchy` sidecar when there is one) and loads it.
/// A TRC is fed to the reader in chunks, so a long take never sits in memory
/// twice (as text and as positions).
fn load(path: &Path, read: ReadArgs) -> Result<Loaded> {
    use std::io::Read as _;

    let shown = path.display().to_string();
    let cannot = |e: std::io::Error| InputError(format!("{shown}: cannot read: {e}"));
    let sidecar_path = sidecar_path(path);
    let sidecar = match std::fs::read(&sidecar_path) {
        Ok(b) => Some((
            sidecar_path.display().to_string(),
            String::from_utf8_lossy(&b).into_owned(),
        )),
        Err(_) => None,
    };
    let sidecar = sidecar.as_ref().map(|(n, t)| (n.as_str(), t.as_str()));
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let options = read.options();
    let mut file = std::fs::File::open(path).map_err(cannot)?;
    let size = file
        .metadata()
        .ok()
        .and_then(|m| usize::try_from(m.len()).ok());
    let mut chunk = vec![0u8; 1 << 20];
    let first = read_full(&mut file, &mut chunk).map_err(cannot)?;
    let format = Format::from_name(&name).or_else(|| Format::sniff(&chunk[..first]));
    let fail =
        |e: mokey_core::LoadError| -> anyhow::Error { InputError(format!("{shown}: {e}")).into() };
    if format == Some(Format::Trc) {
        let mut parser = mokey_core::trc::Parser::new(options.trc, size);
        let mut filled = first;
        loop {
            parser.feed(&chunk[..filled]).map_err(|e| fail(e.into()))?;
            if filled < chunk.len() {
                break;
            }
            filled = read_full(&mut file, &mut chunk).map_err(cannot)?;
            if filled == 0 {
                break;
            }
        }
        let trc = parser.finish().map_err(|e| fail(e.into()))?;
        return mokey_core::load::from_trc(trc, sidecar).map_err(fail);
    }
    let mut bytes = chunk[..first].to_vec();
    file.read_to_end(&mut bytes).map_err(cannot)?;
    mokey_core::load(&name, &bytes, sidecar, &options).map_err(fail)
}

/// Fills `buf` as far as the file allows; returns how much was read.
fn read_full(file: &mut std::fs::File, buf: &mut [u8]) -> std::io::Result<usize> {
    use std::io::Read as _;
    let mut filled = 0;
    while filled < buf.len() {
        match file.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

/// `walk.trc` → `walk.trc.hierarchy`.
fn sidecar_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".hierarchy");
    PathBuf::from(s)
}

#[derive(Serialize)]
struct WarningJson<'a> {
    code: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    line: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    byte: Option<u64>,
    message: &'a str,
}

fn warnings_json(warnings: &[Warning]) -> Value {
    let list: Vec<WarningJson<'_>> = warnings
        .iter()
        .map(|w| WarningJson {
            code: w.code.as_str(),
            line: match w.location {
                Some(Location::Line { line, .. }) => Some(line),
                _ => None,
            },
            byte: match w.location {
                Some(Location::Byte(b)) => Some(b),
                _ => None,
            },
            message: &w.message,
        })
        .collect();
    serde_json::to_value(list).unwrap_or(Value::Null)
}

fn info(path: &Path, as_json: bool, read: ReadArgs) -> Result<()> {
    let loaded = load(path, read)?;
    let m = &loaded.motion;
    let s = &loaded.skeleton;
    let mut parents = Map::new();
    for (i, name) in s.names().iter().enumerate() {
        parents.insert(
            name.clone(),
            s.parent(i)
                .map_or(Value::Null, |p| Value::String(s.names()[p].clone())),
        );
    }
    let root = s.names()[s.root()].clone();
    if as_json {
        let out = json!({
            "format": loaded.format.as_str(),
            "frames": m.frame_count(),
            "markers": m.marker_count(),
            "rate": m.frame_rate_hz,
            "units": m.units.name,
            "missing": m.missing_count(),
            "root": root,
            "parents": parents,
            "warnings": warnings_json(&loaded.warnings),
        });
        println!("{out}");
    } else {
        let duration = m.frame_count().saturating_sub(1) as f64 / m.frame_rate_hz;
        println!("{}", path.display());
        println!(
            "  {} {} frames at {} Hz ({duration:.3} s), {} markers in {}",
            loaded.format.as_str().to_uppercase(),
            m.frame_count(),
            m.frame_rate_hz,
            m.marker_count(),
            m.units.name
        );
        let samples = m.frame_count() * m.marker_count();
        println!(
            "  missing: {} of {samples} samples ({:.1}%)",
            m.missing_count(),
            100.0 * m.missing_count() as f64 / samples.max(1) as f64
        );
        println!("  skeleton ({:?}), root {root}:", s.source);
        print_tree(s);
        for w in &loaded.warnings {
            println!("  warning: {w}");
        }
    }
    Ok(())
}

/// The tree depth first, children indented under their parent.
fn print_tree(s: &mokey_core::Skeleton) {
    let mut children = vec![Vec::new(); s.len()];
    for &i in s.order() {
        if let Some(p) = s.parent(i) {
            children[p].push(i);
        }
    }
    let mut stack = vec![s.root()];
    while let Some(i) = stack.pop() {
        let indent = "  ".repeat(s.depth(i) + 2);
        println!("{indent}{}", s.names()[i]);
        stack.extend(children[i].iter().rev());
    }
}

fn convert(input: &Path, output: &Path, decimals: Option<usize>, read: ReadArgs) -> Result<()> {
    let loaded = load(input, read)?;
    for w in &loaded.warnings {
        eprintln!("mokey: warning: {}: {w}", input.display());
    }
    let text = mokey_core::trc::write(
        &loaded.motion,
        &mokey_core::trc::WriteOptions {
            decimals,
            embedded_hierarchy: None,
        },
    );
    std::fs::write(output, text).with_context(|| format!("{}: cannot write", output.display()))?;
    // A tree the file gave (not one we guessed) travels with it as a sidecar.
    if loaded.skeleton.source != mokey_core::SkeletonSource::Inferred {
        let sidecar = sidecar_path(output);
        std::fs::write(&sidecar, loaded.skeleton.to_hierarchy_text())
            .with_context(|| format!("{}: cannot write", sidecar.display()))?;
    }
    println!(
        "wrote {}: {} frames, {} markers",
        output.display(),
        loaded.motion.frame_count(),
        loaded.motion.marker_count()
    );
    Ok(())
}
