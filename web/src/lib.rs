//! The Mokey app: one egui/wgpu program for the desktop and the browser.
//! Drop a capture, watch the original and the recovered skeletons, turn the
//! knobs. Everything but the pixels is `mokey-core`.

pub mod app;
mod channel_work;
mod compute;
pub mod doc;
pub mod engine;
pub mod examples;
pub mod library;
mod link;
mod platform;
pub mod render;
pub mod settings;
mod ui;
pub mod view;
pub mod wire;
#[cfg(target_arch = "wasm32")]
mod worker;

pub use app::MokeyApp;
pub use doc::Doc;
pub use settings::Settings;

/// The browser entry point: starts the app on the page's canvas
/// `#mokey_canvas` (`index.html` calls it; the worker instantiates the same
/// wasm and does not). `example` is the first bundled example's bytes if the
/// page has fetched them already, so the app opens it before its first
/// frame; without them the app fetches it itself.
#[cfg(target_arch = "wasm32")]
#[wasm_bindgen::prelude::wasm_bindgen]
pub fn start(example: Option<Vec<u8>>) {
    use wasm_bindgen::JsCast as _;
    eframe::WebLogger::init(log::LevelFilter::Info).ok();
    let options = eframe::WebOptions {
        depth_buffer: 24,
        ..eframe::WebOptions::default()
    };
    wasm_bindgen_futures::spawn_local(async move {
        let Some(canvas) = web_sys::window()
            .and_then(|w| w.document())
            .and_then(|d| d.get_element_by_id("mokey_canvas"))
            .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
        else {
            web_sys::console::error_1(&"mokey: no canvas #mokey_canvas on the page".into());
            return;
        };
        let result = eframe::WebRunner::new()
            .start(
                canvas,
                options,
                Box::new(|cc| Ok(Box::new(MokeyApp::starting(cc, example)))),
            )
            .await;
        if let Err(e) = result {
            web_sys::console::error_1(&format!("mokey: the app failed to start: {e:?}").into());
        }
    });
}
