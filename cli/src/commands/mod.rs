//! One module per command; `main` dispatches to them.

use std::path::Path;

use anyhow::{Context as _, Result};

pub(crate) mod batch;
pub(crate) mod channels;
pub(crate) mod convert;
pub(crate) mod extract;
pub(crate) mod gltf;
pub(crate) mod info;
pub(crate) mod recover;
pub(crate) mod similar;
pub(crate) mod sweep;

pub(crate) fn write_trc(path: &Path, motion: &mokey_core::Motion) -> Result<()> {
    let text = mokey_core::trc::write(motion, &mokey_core::trc::WriteOptions::default());
    std::fs::write(path, text).with_context(|| format!("{}: cannot write", path.display()))
}
