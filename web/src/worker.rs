//! The engine's side of a Web Worker (`worker.js` beside the page): the
//! same wasm as the app, instantiated in the worker from the module the
//! page compiled. `worker.js` hands each message in and calls
//! [`worker_step`] while work remains, yielding between slices so that a
//! newer request is read.

use std::cell::RefCell;

use wasm_bindgen::prelude::{JsValue, wasm_bindgen};

use crate::engine::Engine;
use crate::wire::{self, ToEngine};

thread_local! {
    static ENGINE: RefCell<Engine> = RefCell::new(Engine::default());
}

/// Takes a message from the page: its JSON, and a file's bytes beside it.
///
/// # Errors
/// A message this build cannot read.
#[wasm_bindgen]
pub fn worker_message(head: &str, bytes: Option<Vec<u8>>) -> Result<(), JsValue> {
    let mut message: ToEngine = wire::from_json(head).map_err(|e| JsValue::from_str(&e))?;
    if let (ToEngine::Open { bytes: into, .. } | ToEngine::Index { bytes: into, .. }, Some(bytes)) =
        (&mut message, bytes)
    {
        *into = bytes;
    }
    ENGINE.with_borrow_mut(|e| e.receive(message));
    Ok(())
}

/// Begins on the page's first example with the default settings before the
/// app has started (`index.html` fetches it while the app's wasm starts):
/// when the app opens the same file and asks, the work under way is its.
#[wasm_bindgen]
pub fn worker_warm(name: &str, bytes: Vec<u8>) {
    let settings = crate::settings::Settings::default();
    ENGINE.with_borrow_mut(|e| {
        e.receive(ToEngine::Open {
            name: name.to_owned(),
            settings: settings.clone(),
            bytes,
        });
        // Id 0: the app's ids start at 1, so this answer is not shown.
        e.receive(ToEngine::Ask { id: 0, settings });
    });
}

/// Works for about `budget_ms`; returns `[busy, reply JSON…]`.
#[wasm_bindgen]
#[must_use]
pub fn worker_step(budget_ms: f64) -> js_sys::Array {
    ENGINE.with_borrow_mut(|e| {
        let busy = e.step(budget_ms);
        let out = js_sys::Array::new();
        out.push(&JsValue::from_bool(busy));
        for reply in e.take_replies() {
            out.push(&JsValue::from_str(&wire::to_json(&reply)));
        }
        out
    })
}
