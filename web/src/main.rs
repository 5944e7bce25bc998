//! The desktop entry point: the same app as the web page, in a window.

#[cfg(not(target_arch = "wasm32"))]
fn main() -> eframe::Result {
    env_logger::init();
    let options = eframe::NativeOptions {
        viewport: eframe::egui::ViewportBuilder::default()
            .with_title("Mokey")
            .with_inner_size([1280.0, 800.0])
            .with_drag_and_drop(true),
        depth_buffer: 24,
        renderer: eframe::Renderer::Wgpu,
        ..eframe::NativeOptions::default()
    };
    eframe::run_native(
        "Mokey",
        options,
        Box::new(|cc| Ok(Box::new(mokey_app::MokeyApp::new(cc)))),
    )
}

#[cfg(target_arch = "wasm32")]
fn main() {}
