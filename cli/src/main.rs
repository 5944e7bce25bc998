//! `mokey`: Mokey's work headless (SPEC §11). Exit status 0 on success, 2 on
//! bad input with a one-line error naming the file and the place.

/// The system allocator with large blocks on huge pages (see `alloc/`).
#[global_allocator]
static ALLOCATOR: mokey_alloc::HugePages = mokey_alloc::HugePages;

use std::path::{Path, PathBuf};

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

use std::process::ExitCode;

use anyhow::{Context as _, Result};
use clap::{Args, Parser, Subcommand};
use mokey_core::extract::{self, Algorithm};
use mokey_core::pipeline;
use mokey_core::recover::Recovery;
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
    /// Extract key frames, recover the motion from them and measure it.
    Extract {
        file: PathBuf,
        #[command(flatten)]
        knobs: Knobs,
        /// Write the key-frame file here.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Write the recovered motion as TRC here.
        #[arg(long)]
        recovered_trc: Option<PathBuf>,
        /// Write the key frames alone (and reference frames) as TRC here.
        #[arg(long)]
        keyframes_trc: Option<PathBuf>,
        /// Write every sample in the TRC outputs, the source's gaps filled
        /// as the representation fills them (by default a sample is written
        /// only where the source had one).
        #[arg(long)]
        fill_gaps: bool,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        mode: ModeArgs,
        #[command(flatten)]
        read: ReadArgs,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Recover the full motion from a key-frame file alone, as TRC.
    Recover {
        keys: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        /// Write every sample, the source's gaps filled (by default a sample
        /// is written only where the source had one).
        #[arg(long)]
        fill_gaps: bool,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Rate against error for several algorithms: a CSV table and an SVG plot.
    Sweep {
        file: PathBuf,
        /// Comma-separated algorithm names.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "cluster3,cluster4,uniform,simplify,optimal"
        )]
        algorithms: Vec<String>,
        /// Comma-separated key-frame rates (0–1).
        #[arg(long, value_delimiter = ',', default_value = "0.02,0.05,0.1,0.2")]
        rates: Vec<f64>,
        #[arg(long, default_value = "linear")]
        recovery: String,
        #[arg(long)]
        csv: Option<PathBuf>,
        #[arg(long)]
        svg: Option<PathBuf>,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        mode: ModeArgs,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// The thesis' experiments on the four fixture motions, as a Markdown
    /// page with SVG figures and a CSV (docs/experiments/).
    Report {
        /// Where the page goes.
        #[arg(long, default_value = "docs/experiments")]
        out: PathBuf,
        /// The folder of fixtures.
        #[arg(long, default_value = "tests/fixtures")]
        fixtures: PathBuf,
        /// A reduced grid (2, 5, 10 % and fewer weights), as CI runs it.
        #[arg(long)]
        quick: bool,
    },
    /// Read any input format and write it as TRC (OpenSim reads it); BVH and
    /// HTR also convert to each other (`OUT.bvh`, `OUT.htr`).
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

/// The knobs of `extract` (SPEC §11).
#[derive(Args, Debug, Clone)]
struct Knobs {
    /// near-optimal (the default) | optimal | cluster1 | cluster2 | cluster3 | cluster4 | window | uniform | simplify.
    #[arg(long)]
    algorithm: Option<String>,
    /// Move the chosen key frames while the recovery error falls.
    #[arg(long)]
    refine: bool,
    /// θ in degrees (clusterings).
    #[arg(long, allow_negative_numbers = true, conflicts_with_all = ["rate", "count"])]
    threshold: Option<f64>,
    /// Target key frames / frames.
    #[arg(long, allow_negative_numbers = true, conflicts_with = "count")]
    rate: Option<f64>,
    /// Target number of key frames.
    #[arg(long)]
    count: Option<usize>,
    /// A: weight of the root's curvature (Cluster 4).
    #[arg(long, allow_negative_numbers = true)]
    curvature_weight: Option<f64>,
    /// B: weight of the root's |torsion| (Cluster 4).
    #[arg(long, allow_negative_numbers = true)]
    torsion_weight: Option<f64>,
    /// Low-pass cutoff (Hz) of the root path before differencing; 0 = none.
    #[arg(long, allow_negative_numbers = true)]
    smoothing: Option<f64>,
    /// Fixed learning rate η for the centres (default: the mean).
    #[arg(long, allow_negative_numbers = true)]
    eta: Option<f64>,
    /// Weights per tree level, comma-separated (depth 1, 2, …).
    #[arg(long, allow_negative_numbers = true, value_delimiter = ',')]
    level_weights: Vec<f64>,
    /// slerp | linear.
    #[arg(long, default_value = "linear")]
    recovery: String,
}

impl Knobs {
    fn request(&self) -> Result<pipeline::Request> {
        let algorithm = match &self.algorithm {
            None => pipeline::DEFAULT_ALGORITHM,
            Some(a) => Algorithm::from_name(a).ok_or_else(|| {
                let names: Vec<&str> = Algorithm::ALL.iter().map(|a| a.as_str()).collect();
                InputError(format!(
                    "--algorithm: expected one of {}, found {a:?}",
                    names.join(", ")
                ))
            })?,
        };
        let recovery = parse_recovery(&self.recovery)?;
        let target = match (self.threshold, self.rate, self.count) {
            (Some(t), _, _) => pipeline::Target::Threshold(t),
            (_, Some(r), _) => pipeline::Target::Rate(r),
            (_, _, Some(k)) => pipeline::Target::Count(k),
            _ => pipeline::DEFAULT_TARGET,
        };
        let mut params = extract::Params::default();
        if let Some(a) = self.curvature_weight {
            params.curvature_weight = a;
        }
        if let Some(b) = self.torsion_weight {
            params.torsion_weight = b;
        }
        if let Some(s) = self.smoothing {
            // 0 turns the low-pass off; anything else is checked as a cut-off.
            params.smoothing_hz = (s != 0.0).then_some(s);
        }
        if let Some(eta) = self.eta {
            params.centre = extract::CentreUpdate::LearningRate(eta);
        }
        params.level_weights.clone_from(&self.level_weights);
        Ok(pipeline::Request {
            algorithm,
            target,
            params,
            recovery,
            refine: self.refine,
        })
    }
}

fn parse_recovery(name: &str) -> Result<Recovery> {
    Recovery::from_name(name).ok_or_else(|| {
        InputError(format!(
            "--recovery: expected slerp or linear, found {name:?}"
        ))
        .into()
    })
}

/// The representation key frames are chosen on (SPEC §3).
#[derive(Args, Debug, Clone)]
struct ModeArgs {
    /// markers | skeletal (default: skeletal for BVH and HTR, markers otherwise).
    #[arg(long)]
    mode: Option<String>,
}

impl ModeArgs {
    fn mode(&self) -> Result<Option<mokey_core::Mode>> {
        self.mode
            .as_deref()
            .map(|m| {
                mokey_core::Mode::from_name(m).ok_or_else(|| {
                    InputError(format!("--mode: expected markers or skeletal, found {m:?}")).into()
                })
            })
            .transpose()
    }
}

/// The pose sequence of a loaded file in the asked mode, with the mode's
/// warnings added to the file's.
fn poses_of(
    path: &Path,
    loaded: &mut Loaded,
    mode: &ModeArgs,
) -> Result<(mokey_core::pose::Poses, mokey_core::Mode)> {
    let (poses, mode, warnings) = loaded
        .poses(mode.mode()?)
        .map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    for w in &warnings {
        eprintln!("mokey: warning: {}: {w}", path.display());
    }
    loaded.warnings.extend(warnings);
    Ok((poses, mode))
}

#[derive(Args, Debug, Clone, Copy)]
struct ReadArgs {
    /// Treat samples written as exactly (0, 0, 0) as missing markers.
    #[arg(long)]
    zeros_missing: bool,
    /// Threads that read a long TRC (default: one per core, at most 8).
    /// `info` reads on one thread: it keeps no positions, which is quicker.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=64))]
    threads: Option<u64>,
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
        Command::Extract {
            file,
            knobs,
            output,
            recovered_trc,
            keyframes_trc,
            fill_gaps,
            json,
            mode,
            read,
            limits,
        } => extract_command(
            &file,
            &knobs,
            &Outputs {
                keys: output.as_deref(),
                recovered_trc: recovered_trc.as_deref(),
                keyframes_trc: keyframes_trc.as_deref(),
                fill_gaps,
            },
            json,
            &mode,
            read,
            limits.limits()?,
        ),
        Command::Recover {
            keys,
            output,
            fill_gaps,
            limits,
        } => recover_command(&keys, &output, fill_gaps, limits.limits()?),
        Command::Report {
            out,
            fixtures,
            quick,
        } => {
            let grid = if quick {
                report::Grid::Quick
            } else {
                report::Grid::Full
            };
            let page = report::run(&fixtures, &out, grid)?;
            outln!("{}", page.display());
            Ok(())
        }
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
    let sidecar = read_sidecar(path);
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
        // The header first, in small pieces, so the threads start as soon
        // as the data rows do.
        let mut fed = 0;
        while fed < first && !parser.in_data() {
            let end = (fed + (64 << 10)).min(first);
            parser.feed(&chunk[fed..end]).map_err(|e| fail(e.into()))?;
            fed = end;
        }
        let trc = if first == chunk.len() {
            read_trc_rest(path, &mut file, fed, size, parser, chunk, read.threads).map_err(|e| {
                match e {
                    RestError::Io(e) => cannot(e).into(),
                    RestError::Parse(e) => fail(e.into()),
                }
            })?
        } else {
            parser
                .feed(&chunk[fed..first])
                .map_err(|e| fail(e.into()))?;
            parser.finish().map_err(|e| fail(e.into()))?
        };
        return mokey_core::load::from_trc(trc, sidecar).map_err(fail);
    }
    let mut bytes = chunk[..first].to_vec();
    file.read_to_end(&mut bytes).map_err(cannot)?;
    mokey_core::load(&name, &bytes, sidecar, &options).map_err(fail)
}

enum RestError {
    Io(std::io::Error),
    Parse(mokey_core::ParseError),
}

/// Below this many bytes of data rows a TRC is read on one thread.
const PARALLEL_FROM: u64 = 8 << 20;

/// Reads the rest of a TRC after its first chunk, of which the parser has
/// been fed the first `fed` bytes. Once the header is behind
/// and much is left, the data rows are cut at line starts into one stretch
/// per core, each read and parsed on its own thread and appended in file
/// order — the same result, warnings and errors as one pass, in about
/// `1/cores` of the time on a long take.
fn read_trc_rest(
    path: &Path,
    file: &mut std::fs::File,
    fed: usize,
    size: Option<usize>,
    mut parser: mokey_core::trc::Parser,
    mut chunk: Vec<u8>,
    threads: Option<u64>,
) -> std::result::Result<mokey_core::trc::TrcFile, RestError> {
    let len = file.metadata().map_err(RestError::Io)?.len();
    // The file's next byte to read, and the first not yet fed.
    let next = chunk.len() as u64;
    let at = fed as u64;
    let threads = threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map_or(1, std::num::NonZero::get)
            .min(8) as u64
    });
    if !parser.in_data() || threads < 2 || len.saturating_sub(at) < PARALLEL_FROM || size.is_none()
    {
        parser.feed(&chunk[fed..]).map_err(RestError::Parse)?;
        feed_until(file, &mut chunk, u64::MAX, &mut parser)?;
        return parser.finish().map_err(RestError::Parse);
    }
    // Stretch k starts at the first line start at or after at + k·len/threads.
    let mut bounds = vec![at];
    for k in 1..threads {
        let guess = at + (len - at) * k / threads;
        let start = line_start_from(path, guess.max(*bounds.last().unwrap_or(&at)))
            .map_err(RestError::Io)?;
        bounds.push(start);
    }
    bounds.push(len);
    bounds.dedup();
    // Each worker sends its rows on every few MiB, so the main thread,
    // done with its own stretch, appends them while the workers still read.
    std::thread::scope(|scope| {
        let workers: Vec<_> = bounds[1..]
            .windows(2)
            .map(|w| {
                let (start, end) = (w[0], w[1]);
                let part = parser.part(Some(BATCH));
                let (send, receive) = std::sync::mpsc::channel();
                scope.spawn(move || {
                    let result = read_stretch(path, start, end, end == len, part, &send);
                    if let Err(e) = result {
                        let _ = send.send(Err(e));
                    }
                });
                receive
            })
            .collect();
        // The rest of the first chunk, then on to the first worker's start
        // (which may lie inside that chunk: then only part of it is fed).
        let own = usize::try_from(bounds[1] - at).unwrap_or(usize::MAX);
        let in_chunk = (chunk.len() - fed).min(own);
        parser
            .feed(&chunk[fed..fed + in_chunk])
            .map_err(RestError::Parse)?;
        feed_until(
            file,
            &mut chunk,
            bounds[1].saturating_sub(next),
            &mut parser,
        )?;
        for receive in workers {
            for batch in receive {
                match batch {
                    Ok(part) => parser.append(part).map_err(RestError::Parse)?,
                    Err(RestError::Parse(e)) => {
                        return Err(RestError::Parse(parser.part_error(e)));
                    }
                    Err(e) => return Err(e),
                }
            }
        }
        Ok(())
    })?;
    parser.finish().map_err(RestError::Parse)
}

/// Rows a worker reads before passing them on, in bytes of the file.
const BATCH: usize = 4 << 20;

/// A worker: reads the file from `start` to `end` (on to its end if `last`,
/// should it have grown) into `part`, sending the rows on in batches.
fn read_stretch(
    path: &Path,
    start: u64,
    end: u64,
    last: bool,
    part: Option<mokey_core::trc::Parser>,
    send: &std::sync::mpsc::Sender<std::result::Result<mokey_core::trc::Parser, RestError>>,
) -> std::result::Result<(), RestError> {
    use std::io::Seek as _;
    let mut part =
        part.ok_or_else(|| RestError::Io(std::io::Error::other("the reader left the data rows")))?;
    let mut file = std::fs::File::open(path).map_err(RestError::Io)?;
    file.seek(std::io::SeekFrom::Start(start))
        .map_err(RestError::Io)?;
    let mut chunk = vec![0u8; 1 << 20];
    let mut left = if last { u64::MAX } else { end - start };
    while left > 0 {
        let want = left.min(BATCH as u64);
        let read = feed_until(&mut file, &mut chunk, want, &mut part)?;
        left -= read;
        if read < want {
            break; // The file ended.
        }
        if left > 0
            && let Some(done) = part.take_part(Some(BATCH))
            // The main thread stopped listening: it met an error.
            && send.send(Ok(done)).is_err()
        {
            return Ok(());
        }
    }
    let _ = send.send(Ok(part));
    Ok(())
}

/// Feeds `parser` from `file` until `limit` bytes are read or the file
/// ends; returns how many were read.
fn feed_until(
    file: &mut std::fs::File,
    chunk: &mut [u8],
    limit: u64,
    parser: &mut mokey_core::trc::Parser,
) -> std::result::Result<u64, RestError> {
    let mut read = 0;
    while read < limit {
        let limit = limit - read;
        let want = usize::try_from(limit).map_or(chunk.len(), |l| l.min(chunk.len()));
        let filled = read_full(file, &mut chunk[..want]).map_err(RestError::Io)?;
        if filled == 0 {
            break;
        }
        parser.feed(&chunk[..filled]).map_err(RestError::Parse)?;
        read += filled as u64;
    }
    Ok(read)
}

/// The offset of the first line start at or after `from`.
fn line_start_from(path: &Path, from: u64) -> std::io::Result<u64> {
    use std::io::Seek as _;
    let mut file = std::fs::File::open(path)?;
    file.seek(std::io::SeekFrom::Start(from.saturating_sub(1)))?;
    let mut window = vec![0u8; 64 << 10];
    let mut at = from.saturating_sub(1);
    loop {
        let filled = read_full(&mut file, &mut window)?;
        if filled == 0 {
            return Ok(at);
        }
        if let Some(i) = memchr::memchr(b'\n', &window[..filled]) {
            return Ok(at + i as u64 + 1);
        }
        at += filled as u64;
    }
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
/// The `.hierarchy` sidecar's name and text, when there is one.
fn read_sidecar(path: &Path) -> Option<(String, String)> {
    let sidecar_path = sidecar_path(path);
    let bytes = std::fs::read(&sidecar_path).ok()?;
    Some((
        sidecar_path.display().to_string(),
        String::from_utf8_lossy(&bytes).into_owned(),
    ))
}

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

/// The info of a file. A TRC is read without keeping its positions
/// ([`mokey_core::trc::SummaryParser`], on one thread: it is several times
/// quicker than a full read on both), and only the rows tree inference
/// samples are read again; other formats are loaded whole.
fn file_info(path: &Path, read: ReadArgs) -> Result<mokey_core::load::Info> {
    let shown = path.display().to_string();
    let cannot = |e: std::io::Error| InputError(format!("{shown}: cannot read: {e}"));
    let fail =
        |e: mokey_core::LoadError| -> anyhow::Error { InputError(format!("{shown}: {e}")).into() };
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let by_name = Format::from_name(&name);
    if by_name.is_some_and(|f| f != Format::Trc) {
        return Ok(mokey_core::load::Info::of(&load(path, read)?));
    }
    let mut file = std::fs::File::open(path).map_err(cannot)?;
    let metadata = file.metadata().map_err(cannot)?;
    if !metadata.is_file() {
        // A pipe (`<(gunzip -c take.trc.gz)`) cannot be read twice: loaded whole.
        return Ok(mokey_core::load::Info::of(&load(path, read)?));
    }
    let size = usize::try_from(metadata.len()).ok();
    let mut chunk = vec![0u8; 1 << 20];
    let first = read_full(&mut file, &mut chunk).map_err(cannot)?;
    if by_name.or_else(|| Format::sniff(&chunk[..first])) != Some(Format::Trc) {
        // Named oddly and not a TRC inside: loaded as whatever it is.
        return Ok(mokey_core::load::Info::of(&load(path, read)?));
    }
    let mut parser = mokey_core::trc::SummaryParser::new(read.options().trc, size);
    let mut filled = first;
    while filled > 0 {
        parser.feed(&chunk[..filled]).map_err(|e| fail(e.into()))?;
        filled = read_full(&mut file, &mut chunk).map_err(cannot)?;
    }
    let summary = parser.finish().map_err(|e| fail(e.into()))?;
    // Each sampled row from its offset to the next row's (or the end).
    let len = file.metadata().map_err(cannot)?.len();
    let rows = summary.sampled_rows();
    let mut lines = Vec::with_capacity(rows.len());
    for &r in &rows {
        let start = summary.row_offsets[r];
        let end = summary.row_offsets.get(r + 1).copied().unwrap_or(len);
        lines.push(read_range(&mut file, start, end.saturating_sub(start)).map_err(cannot)?);
    }
    let lines: Vec<&[u8]> = lines.iter().map(Vec::as_slice).collect();
    let sidecar = read_sidecar(path);
    let sidecar = sidecar.as_ref().map(|(n, t)| (n.as_str(), t.as_str()));
    mokey_core::load::Info::of_summary(summary, &lines, sidecar).map_err(fail)
}

/// `len` bytes of `file` from `start` (fewer at its end).
fn read_range(file: &mut std::fs::File, start: u64, len: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Seek as _;
    file.seek(std::io::SeekFrom::Start(start))?;
    let mut buf = vec![0u8; usize::try_from(len).unwrap_or(usize::MAX).min(64 << 20)];
    let filled = read_full(file, &mut buf)?;
    buf.truncate(filled);
    Ok(buf)
}

fn info(path: &Path, as_json: bool, read: ReadArgs) -> Result<()> {
    let info = file_info(path, read)?;
    let s = &info.skeleton;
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
            "format": info.format.as_str(),
            "frames": info.frames,
            "markers": info.markers,
            "rate": info.frame_rate_hz,
            "units": info.units.name,
            "missing": info.missing,
            "root": root,
            "parents": parents,
            "warnings": warnings_json(&info.warnings),
        });
        outln!("{out}");
    } else {
        let duration = info.frames.saturating_sub(1) as f64 / info.frame_rate_hz;
        outln!("{}", path.display());
        outln!(
            "  {} {} frames at {} Hz ({duration:.3} s), {} markers in {}",
            info.format.as_str().to_uppercase(),
            info.frames,
            info.frame_rate_hz,
            info.markers,
            info.units.name
        );
        let samples = info.frames * info.markers;
        outln!(
            "  missing: {} of {samples} samples ({:.1}%)",
            info.missing,
            100.0 * info.missing as f64 / samples.max(1) as f64
        );
        outln!("  skeleton ({:?}), root {root}:", s.source);
        print_tree(s);
        for w in &info.warnings {
            outln!("  warning: {w}");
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
        outln!("{indent}{}", s.names()[i]);
        stack.extend(children[i].iter().rev());
    }
}

fn convert(input: &Path, output: &Path, decimals: Option<usize>, read: ReadArgs) -> Result<()> {
    let loaded = load(input, read)?;
    for w in &loaded.warnings {
        eprintln!("mokey: warning: {}: {w}", input.display());
    }
    let out_format = Format::from_name(&output.to_string_lossy());
    if matches!(out_format, Some(Format::Bvh | Format::Htr)) {
        // Rotation formats from rotation data: the figure, not positions.
        let Some(figure) = &loaded.figure else {
            return Err(InputError(format!(
                "{}: a {} file holds positions only; it converts to TRC, not to {}",
                input.display(),
                loaded.format.as_str(),
                output.display()
            ))
            .into());
        };
        // Where the source had no data (HTR's no-data mark): each joint
        // missing in a frame whose parent is not, the top of each gap.
        let m = &loaded.motion;
        let n = m.marker_count();
        let mut no_data = Vec::new();
        if m.missing_count() > 0 && n == figure.joint_count() {
            for f in 0..m.frame_count() {
                for j in 0..n {
                    let parent_there = figure.parents[j].is_none_or(|p| m.position(f, p).is_some());
                    if m.position(f, j).is_none() && parent_there {
                        no_data.push((f, j));
                    }
                }
            }
        }
        let text = if out_format == Some(Format::Bvh) {
            if !no_data.is_empty() {
                eprintln!(
                    "mokey: warning: {}: BVH has no missing values: {} joint frames the source has no data for are written with the held values the representation uses",
                    output.display(),
                    no_data.len()
                );
            }
            mokey_core::bvh::write(&mokey_core::bvh::from_articulated(
                figure,
                mokey_core::articulated::EulerOrder::ZYX,
            ))
        } else {
            mokey_core::htr::write_with_gaps(
                figure,
                &mokey_core::htr::WriteOptions::default(),
                &no_data,
            )
        };
        std::fs::write(output, text)
            .with_context(|| format!("{}: cannot write", output.display()))?;
        outln!(
            "wrote {}: {} frames, {} joints",
            output.display(),
            figure.frames,
            figure.joint_count()
        );
        return Ok(());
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
    outln!(
        "wrote {}: {} frames, {} markers",
        output.display(),
        loaded.motion.frame_count(),
        loaded.motion.marker_count()
    );
    Ok(())
}

mod limits;
mod plot;
mod progress;
mod report;
mod sweep;

use limits::LimitArgs;
use progress::ProgressLine;

/// Where `extract` writes, and how.
struct Outputs<'a> {
    keys: Option<&'a Path>,
    recovered_trc: Option<&'a Path>,
    keyframes_trc: Option<&'a Path>,
    fill_gaps: bool,
}

fn extract_command(
    path: &Path,
    knobs: &Knobs,
    outputs: &Outputs<'_>,
    as_json: bool,
    mode: &ModeArgs,
    read: ReadArgs,
    limits: mokey_core::cost::Limits,
) -> Result<()> {
    let request = knobs.request()?;
    let mut loaded = load(path, read)?;
    let start = std::time::Instant::now();
    let (poses, mode) = poses_of(path, &mut loaded, mode)?;
    let refused = |e: pipeline::RequestError| InputError(format!("{}: {e}", path.display()));
    request.validate(poses.rate_hz()).map_err(refused)?;
    mokey_core::cost::check_cost(&poses, &request, &limits).map_err(refused)?;
    let mut progress = ProgressLine::new(as_json);
    let (selection, threshold) =
        pipeline::select_reporting(&poses, &request, &mut None, &mut |p| progress.report(p))
            .map_err(refused)?;
    drop(progress);
    let outcome = pipeline::finish(&poses, &loaded.motion, &request, selection, threshold);
    let elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
    let m = &outcome.measures;
    let names = &poses.skeleton().names();
    let mut notes = measure_warnings(m, names);
    let writes_trc = outputs.recovered_trc.is_some() || outputs.keyframes_trc.is_some();
    if outputs.fill_gaps && writes_trc {
        let missing = outcome
            .keyfile
            .presence
            .as_ref()
            .map_or(0, mokey_core::presence::Presence::missing_count);
        notes.push(Warning::new(
            mokey_core::WarningCode::FilledGaps,
            format!(
                "--fill-gaps: the TRC outputs hold {missing} samples the source does not have, filled by the representation"
            ),
        ));
    }
    for w in &notes {
        eprintln!("mokey: warning: {}: {w}", path.display());
    }
    if let Some(out) = outputs.keys {
        std::fs::write(out, &outcome.keyfile_bytes)
            .with_context(|| format!("{}: cannot write", out.display()))?;
    }
    let recovered = if outputs.fill_gaps {
        outcome.recovered.clone()
    } else {
        outcome.recovered_as_source()
    };
    if let Some(out) = outputs.recovered_trc {
        let m = loaded.motion.with_positions(recovered.clone());
        write_trc(out, &m)?;
    }
    if let Some(out) = outputs.keyframes_trc {
        let anchors = outcome.keyfile.anchors();
        let frames: Vec<usize> = anchors.iter().map(|a| a.frame).collect();
        let n = loaded.motion.marker_count();
        let mut positions = Vec::with_capacity(frames.len() * n);
        for &f in &frames {
            positions.extend_from_slice(&recovered[f * n..(f + 1) * n]);
        }
        let m = mokey_core::Motion::new(
            loaded.motion.marker_names.clone(),
            loaded.motion.frame_rate_hz,
            loaded.motion.units.clone(),
            frames
                .iter()
                .map(|&f| loaded.motion.frame_numbers[f])
                .collect(),
            frames
                .iter()
                .map(|&f| loaded.motion.times_secs[f])
                .collect(),
            positions,
        );
        write_trc(out, &m)?;
    }
    loaded.warnings.extend(notes);
    let keyframes = outcome.selection.keyframes();
    if as_json {
        let worst = m
            .worst
            .map(|w| json!({"frame": w.frame, "marker": names[w.marker], "error_mm": w.error_mm}));
        let per_marker: Vec<Value> = names
            .iter()
            .zip(m.per_marker_mm.iter().zip(&m.per_marker_samples))
            .map(|(name, (e, n))| json!({"marker": name, "mean_error_mm": e, "samples": n}))
            .collect();
        let out = json!({
            "frames": m.frames,
            "keyframes": keyframes,
            "reference_frames": m.reference_frames,
            "keyframe_rate": m.keyframe_rate,
            "mean_error_mm": m.mean_error(),
            "max_error_mm": m.measured().then_some(m.max_error_mm),
            "payload_bytes": outcome.payload_bytes,
            "elapsed_ms": elapsed_ms,
            "algorithm": request.algorithm.as_str(),
            "recovery": request.recovery.as_str(),
            "mode": mode.as_str(),
            "threshold_deg": outcome.threshold_deg,
            "max_error_frame": m.measured().then_some(m.max_error_frame),
            "worst_sample": worst,
            "raw_bytes": outcome.raw_bytes,
            "measured_samples": m.measured_samples,
            "measured_frames": m.frames - m.frames_without_markers,
            "per_marker": per_marker,
            "warnings": warnings_json(&loaded.warnings),
        });
        outln!("{out}");
    } else {
        outln!(
            "{}: {} with {} recovery{}",
            path.display(),
            request.algorithm.as_str(),
            request.recovery.as_str(),
            outcome
                .threshold_deg
                .map_or_else(String::new, |t| format!(", θ = {t:.4}°"))
        );
        outln!(
            "  key frames {} of {} ({:.2}%), reference frames {}",
            keyframes.len(),
            m.frames,
            100.0 * m.keyframe_rate,
            m.reference_frames
        );
        if m.measured() {
            outln!(
                "  error: mean {:.3} mm, max {:.3} mm (frame {}), over {} samples",
                m.mean_error_mm,
                m.max_error_mm,
                m.max_error_frame,
                m.measured_samples
            );
        } else {
            outln!("  error: none measured (the take has no position to measure against)");
        }
        outln!(
            "  payload {} bytes ({:.2}% of {} raw f32 bytes), {elapsed_ms:.1} ms",
            outcome.payload_bytes,
            100.0 * outcome.payload_bytes as f64 / outcome.raw_bytes.max(1) as f64,
            outcome.raw_bytes
        );
        for w in &loaded.warnings {
            outln!("  warning: {w}");
        }
    }
    Ok(())
}

/// What the measures cannot say: a take with nothing to measure, markers
/// the source never has.
fn measure_warnings(m: &mokey_core::measure::Measures, names: &[String]) -> Vec<Warning> {
    let mut out = Vec::new();
    if !m.measured() {
        out.push(Warning::new(
            mokey_core::WarningCode::NoMeasuredSample,
            "no sample has a position in the source, so no error can be measured (mean_error_mm is null)",
        ));
        return out;
    }
    let unmeasured: Vec<&str> = names
        .iter()
        .zip(&m.per_marker_samples)
        .filter(|(_, n)| **n == 0)
        .map(|(name, _)| name.as_str())
        .collect();
    if !unmeasured.is_empty() {
        out.push(Warning::new(
            mokey_core::WarningCode::UnmeasuredMarker,
            format!(
                "{} markers have no sample to measure (their mean_error_mm is null): {}",
                unmeasured.len(),
                unmeasured.join(", ")
            ),
        ));
    }
    out
}

fn write_trc(path: &Path, motion: &mokey_core::Motion) -> Result<()> {
    let text = mokey_core::trc::write(motion, &mokey_core::trc::WriteOptions::default());
    std::fs::write(path, text).with_context(|| format!("{}: cannot write", path.display()))
}

fn recover_command(
    keys: &Path,
    output: &Path,
    fill_gaps: bool,
    limits: mokey_core::cost::Limits,
) -> Result<()> {
    let bytes = std::fs::read(keys)
        .map_err(|e| InputError(format!("{}: cannot read: {e}", keys.display())))?;
    let file = mokey_core::keyfile::KeyFile::from_bytes(&bytes)
        .map_err(|e| InputError(format!("{}: {e}", keys.display())))?;
    // The recovered positions, and the TRC text of them: refused before
    // either is allocated when they would pass the limit.
    let need = file.recovery_bytes().saturating_mul(4);
    if need > limits.max_bytes {
        return Err(InputError(format!(
            "{}: {} frames × {} nodes need about {} to recover, above the limit of {} (--max-memory)",
            keys.display(),
            file.frames,
            file.rig.node_count(),
            mokey_core::cost::human_bytes(need),
            mokey_core::cost::human_bytes(limits.max_bytes)
        ))
        .into());
    }
    let positions = if fill_gaps {
        file.recover()
    } else {
        file.recover_as_source()
    };
    match &file.presence {
        None => eprintln!(
            "mokey: warning: {}: a key-frame file of version 1 to 3 does not record which samples the source had; every sample is written",
            keys.display()
        ),
        Some(mask) if fill_gaps && !mask.is_full() => eprintln!(
            "mokey: warning: {}: --fill-gaps: {} holds {} samples the source does not have, filled by the representation",
            keys.display(),
            output.display(),
            mask.missing_count()
        ),
        Some(_) => {}
    }
    let frames = file.frames;
    let motion = mokey_core::Motion::new(
        file.rig.skeleton.names().to_vec(),
        file.rate_hz,
        mokey_core::Units::new(file.units.clone()),
        // The reader checked that these do not overflow.
        (0..frames as i64)
            .map(|k| file.first_frame_number.saturating_add(k))
            .collect(),
        (0..frames)
            .map(|k| file.first_time_secs + k as f64 / file.rate_hz)
            .collect(),
        positions,
    );
    write_trc(output, &motion)?;
    let sidecar = sidecar_path(output);
    std::fs::write(&sidecar, file.rig.skeleton.to_hierarchy_text())
        .with_context(|| format!("{}: cannot write", sidecar.display()))?;
    let (keys_n, refs) = file.counts();
    outln!(
        "wrote {}: {frames} frames from {keys_n} key frames and {refs} reference frames ({})",
        output.display(),
        file.algorithm
    );
    Ok(())
}
