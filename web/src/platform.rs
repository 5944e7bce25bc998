//! What differs between the desktop and the browser: the clock,
//! files in and out, the window title and the log.

use std::sync::{Arc, Mutex};

use eframe::egui;

type Inbox = Arc<Mutex<Vec<(String, Result<Vec<u8>, String>)>>>;

/// The extensions of the captures Mokey reads.
const EXTENSIONS: [&str; 4] = ["trc", "c3d", "bvh", "htr"];

fn deliver(inbox: &Inbox, name: String, bytes: Result<Vec<u8>, String>, ctx: &egui::Context) {
    if let Ok(mut v) = inbox.lock() {
        v.push((name, bytes));
    }
    ctx.request_repaint();
}

#[cfg(not(target_arch = "wasm32"))]
mod imp {
    use super::{Inbox, deliver, egui};

    pub fn now_ms() -> f64 {
        use std::sync::OnceLock;
        static START: OnceLock<std::time::Instant> = OnceLock::new();
        START
            .get_or_init(std::time::Instant::now)
            .elapsed()
            .as_secs_f64()
            * 1e3
    }

    pub fn log(line: &str) {
        log::info!("{line}");
    }

    pub fn set_title(ctx: &egui::Context, title: &str) {
        ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.to_owned()));
    }

    pub fn read_dropped(
        file: egui::DroppedFileHandle,
        name: String,
        inbox: Inbox,
        ctx: egui::Context,
        _early: Option<crate::link::Opener>,
    ) {
        deliver(&inbox, name, file.bytes(), &ctx);
    }

    pub fn pick_file(inbox: Inbox, ctx: egui::Context) {
        std::thread::spawn(move || {
            let Some(path) = rfd::FileDialog::new()
                .add_filter("motion capture", &["trc", "c3d", "bvh", "htr"])
                .add_filter("any file", &["*"])
                .pick_file()
            else {
                return;
            };
            let name = path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            deliver(
                &inbox,
                name,
                std::fs::read(&path).map_err(|e| e.to_string()),
                &ctx,
            );
        });
    }

    /// Several captures, each delivered as it is read.
    pub fn pick_files(inbox: Inbox, ctx: egui::Context) {
        std::thread::spawn(move || {
            let Some(paths) = rfd::FileDialog::new()
                .add_filter("motion capture", &super::EXTENSIONS)
                .pick_files()
            else {
                return;
            };
            for path in paths {
                deliver_path(&inbox, &path, &ctx);
            }
        });
    }

    /// Every capture under a folder (by extension, recursively).
    pub fn pick_folder(inbox: Inbox, ctx: egui::Context) {
        std::thread::spawn(move || {
            let Some(dir) = rfd::FileDialog::new().pick_folder() else {
                return;
            };
            let mut found = Vec::new();
            walk(&dir, &mut found);
            found.sort();
            for path in found {
                deliver_path(&inbox, &path, &ctx);
            }
        });
    }

    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                walk(&path, out);
            } else if path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| super::EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
            {
                out.push(path);
            }
        }
    }

    fn deliver_path(inbox: &Inbox, path: &std::path::Path, ctx: &egui::Context) {
        let name = path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        deliver(
            inbox,
            name,
            std::fs::read(path).map_err(|e| e.to_string()),
            ctx,
        );
    }

    pub fn save(name: &str, bytes: Vec<u8>) {
        let name = name.to_owned();
        std::thread::spawn(move || {
            if let Some(path) = rfd::FileDialog::new().set_file_name(&name).save_file()
                && let Err(e) = std::fs::write(&path, bytes)
            {
                log::error!("{}: cannot write: {e}", path.display());
            }
        });
    }
}

#[cfg(target_arch = "wasm32")]
mod imp {
    use super::{Inbox, deliver, egui};
    use wasm_bindgen::JsCast as _;

    /// The page's clock, or the worker's.
    pub fn now_ms() -> f64 {
        js_sys::Reflect::get(&js_sys::global(), &"performance".into())
            .ok()
            .and_then(|p| p.dyn_into::<web_sys::Performance>().ok())
            .map_or(0.0, |p| p.now())
    }

    pub fn log(line: &str) {
        web_sys::console::log_1(&line.into());
    }

    pub fn set_title(_ctx: &egui::Context, title: &str) {
        if let Some(doc) = web_sys::window().and_then(|w| w.document()) {
            doc.set_title(title);
        }
        log(&format!("mokey status: {title}"));
    }

    /// Reads a dropped file; `early` takes its bytes at once (the worker
    /// starts reading them before the app's next frame).
    pub fn read_dropped(
        file: egui::DroppedFileHandle,
        name: String,
        inbox: Inbox,
        ctx: egui::Context,
        early: Option<crate::link::Opener>,
    ) {
        wasm_bindgen_futures::spawn_local(async move {
            let bytes = file.bytes_async().await;
            if let (Some(early), Ok(b)) = (early, &bytes) {
                early(&name, b);
            }
            deliver(&inbox, name, bytes, &ctx);
        });
    }

    pub fn pick_file(inbox: Inbox, ctx: egui::Context) {
        wasm_bindgen_futures::spawn_local(async move {
            let Some(file) = rfd::AsyncFileDialog::new()
                .add_filter("motion capture", &["trc", "c3d", "bvh", "htr"])
                .pick_file()
                .await
            else {
                return;
            };
            let name = file.file_name();
            let bytes = file.read().await;
            deliver(&inbox, name, Ok(bytes), &ctx);
        });
    }

    /// Several captures, each delivered as it is read.
    pub fn pick_files(inbox: Inbox, ctx: egui::Context) {
        wasm_bindgen_futures::spawn_local(async move {
            let Some(files) = rfd::AsyncFileDialog::new()
                .add_filter("motion capture", &super::EXTENSIONS)
                .pick_files()
                .await
            else {
                return;
            };
            for file in files {
                let name = file.file_name();
                let bytes = file.read().await;
                deliver(&inbox, name, Ok(bytes), &ctx);
            }
        });
    }

    /// Fetches a file served beside the page.
    pub fn fetch(url: &str, name: String, inbox: Inbox, ctx: egui::Context) {
        let url = url.to_owned();
        wasm_bindgen_futures::spawn_local(async move {
            let result: Result<Vec<u8>, String> = async {
                let window = web_sys::window().ok_or("no window")?;
                let response = wasm_bindgen_futures::JsFuture::from(window.fetch_with_str(&url))
                    .await
                    .map_err(|e| format!("{e:?}"))?;
                let response: web_sys::Response =
                    response.dyn_into().map_err(|e| format!("{e:?}"))?;
                if !response.ok() {
                    return Err(format!("HTTP {} for {url}", response.status()));
                }
                let buffer = wasm_bindgen_futures::JsFuture::from(
                    response.array_buffer().map_err(|e| format!("{e:?}"))?,
                )
                .await
                .map_err(|e| format!("{e:?}"))?;
                Ok(js_sys::Uint8Array::new(&buffer).to_vec())
            }
            .await;
            deliver(&inbox, name, result, &ctx);
        });
    }

    /// A download of `bytes` named `name`.
    pub fn save(name: &str, bytes: Vec<u8>) {
        let result = (|| -> Option<()> {
            let window = web_sys::window()?;
            let document = window.document()?;
            let array = js_sys::Uint8Array::from(bytes.as_slice());
            let parts = js_sys::Array::of1(&array);
            let blob = web_sys::Blob::new_with_u8_array_sequence(&parts).ok()?;
            let url = web_sys::Url::create_object_url_with_blob(&blob).ok()?;
            let a: web_sys::HtmlAnchorElement =
                document.create_element("a").ok()?.dyn_into().ok()?;
            a.set_href(&url);
            a.set_download(name);
            a.click();
            web_sys::Url::revoke_object_url(&url).ok()?;
            Some(())
        })();
        if result.is_none() {
            log(&format!("mokey: cannot download {name}"));
        }
    }
}

pub use imp::*;
