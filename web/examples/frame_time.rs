//! UI frame time with a long motion loaded (issue 5's number): the real
//! app under egui_kittest (CPU only: layout, plots, the scene built for
//! the GPU, but no GPU), test_walking.trc's rows tiled to ≥ 10 000 frames
//! × 40 markers, playing. Also the time of one recompute per algorithm.
//!
//!   cargo run --release -p mokey-app --example frame_time
#![expect(clippy::unwrap_used, reason = "a measurement script")]

use std::time::Instant;

use egui_kittest::Harness;
use mokey_app::{MokeyApp, Settings};

fn tiled(min_frames: usize) -> Vec<u8> {
    let text = String::from_utf8(mokey_tests::fixture("opensim-core/test_walking.trc")).unwrap();
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let names = lines.iter().position(|l| l.starts_with("Frame#")).unwrap();
    let (head, rows) = lines.split_at(names + 2);
    let rows: Vec<&str> = rows
        .iter()
        .copied()
        .filter(|l| !l.trim().is_empty())
        .collect();
    let mut out: String = head.concat();
    let mut frame = 0;
    while frame < min_frames {
        for r in &rows {
            let mut fields: Vec<&str> = r.trim_end_matches(['\n', '\r']).split('\t').collect();
            let number = (frame + 1).to_string();
            let time = format!("{:.6}", frame as f64 / 250.0);
            fields[0] = &number;
            fields[1] = &time;
            out.push_str(&fields.join("\t"));
            out.push('\n');
            frame += 1;
        }
    }
    out.into_bytes()
}

fn main() {
    let bytes = tiled(10_000);
    for algorithm in ["uniform", "cluster3", "cluster4", "simplify", "optimal"] {
        let settings = Settings {
            algorithm: algorithm.to_owned(),
            ..Settings::default()
        };
        let mut h = Harness::builder()
            .with_size(eframe::egui::vec2(1280.0, 800.0))
            .build_eframe(move |_cc| MokeyApp::with_settings(settings, false));
        let t = Instant::now();
        h.state_mut().open_bytes("test_walking_tiled.trc", &bytes);
        let load_ms = t.elapsed().as_secs_f64() * 1e3;
        h.run_steps(1);
        let c = h.state().computed.as_ref().unwrap();
        let frames = h.state().doc.as_ref().unwrap().poses.frame_count();
        println!(
            "{algorithm:9} load {load_ms:7.1} ms, recompute {:8.1} ms ({frames} frames, {} key frames)",
            c.elapsed_ms,
            c.measures().keyframes
        );
        if algorithm == "uniform" {
            h.state_mut().playing = true;
            h.run_steps(5);
            let steps = 200;
            let t = Instant::now();
            h.run_steps(steps);
            let per = t.elapsed().as_secs_f64() * 1e3 / steps as f64;
            println!("UI frame (CPU, playing, no GPU): {per:.2} ms per frame over {steps} frames");
        }
    }
}
