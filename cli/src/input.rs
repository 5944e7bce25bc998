//! Reading a capture from disk: the whole file, a TRC fed to the reader in
//! chunks (in parallel stretches from 8 MiB up), the `.hierarchy` sidecar,
//! the header-only reading of `info`, and the error that means bad input
//! (exit status 2).

use std::path::{Path, PathBuf};

use anyhow::Result;
use mokey_core::{Format, Loaded};

use crate::args::{ModeArgs, ReadArgs};

/// An error in the input (exit 2), as opposed to a failure of the machine.
#[derive(Debug)]
pub(crate) struct InputError(pub(crate) String);

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

/// Reads a file (and its `.hierarchy` sidecar when there is one) and loads it.
/// A TRC is fed to the reader in chunks, so a long take never sits in memory
/// twice (as text and as positions).
pub(crate) fn load(path: &Path, read: ReadArgs) -> Result<Loaded> {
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

pub(crate) enum RestError {
    Io(std::io::Error),
    Parse(mokey_core::ParseError),
}

/// Below this many bytes of data rows a TRC is read on one thread.
pub(crate) const PARALLEL_FROM: u64 = 8 << 20;

/// Reads the rest of a TRC after its first chunk, of which the parser has
/// been fed the first `fed` bytes. Once the header is behind
/// and much is left, the data rows are cut at line starts into one stretch
/// per core, each read and parsed on its own thread and appended in file
/// order — the same result, warnings and errors as one pass, in about
/// `1/cores` of the time on a long take.
pub(crate) fn read_trc_rest(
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
pub(crate) const BATCH: usize = 4 << 20;

/// A worker: reads the file from `start` to `end` (on to its end if `last`,
/// should it have grown) into `part`, sending the rows on in batches.
pub(crate) fn read_stretch(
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
pub(crate) fn feed_until(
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
pub(crate) fn line_start_from(path: &Path, from: u64) -> std::io::Result<u64> {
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
pub(crate) fn read_full(file: &mut std::fs::File, buf: &mut [u8]) -> std::io::Result<usize> {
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
pub(crate) fn read_sidecar(path: &Path) -> Option<(String, String)> {
    let sidecar_path = sidecar_path(path);
    let bytes = std::fs::read(&sidecar_path).ok()?;
    Some((
        sidecar_path.display().to_string(),
        String::from_utf8_lossy(&bytes).into_owned(),
    ))
}

pub(crate) fn sidecar_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".hierarchy");
    PathBuf::from(s)
}

/// The info of a file. A TRC is read without keeping its positions
/// ([`mokey_core::trc::SummaryParser`], on one thread: it is several times
/// quicker than a full read on both), and only the rows tree inference
/// samples are read again; other formats are loaded whole.
pub(crate) fn file_info(path: &Path, read: ReadArgs) -> Result<mokey_core::load::Info> {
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
pub(crate) fn read_range(
    file: &mut std::fs::File,
    start: u64,
    len: u64,
) -> std::io::Result<Vec<u8>> {
    use std::io::Seek as _;
    file.seek(std::io::SeekFrom::Start(start))?;
    let mut buf = vec![0u8; usize::try_from(len).unwrap_or(usize::MAX).min(64 << 20)];
    let filled = read_full(file, &mut buf)?;
    buf.truncate(filled);
    Ok(buf)
}

/// The pose sequence of a loaded file in the asked mode, with the mode's
/// warnings added to the file's.
pub(crate) fn poses_of(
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
