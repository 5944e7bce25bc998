//! How the app reaches the engine, one interface for three places: a Web
//! Worker in the browser (the page starts it before the app's first frame,
//! `index.html`), a thread on the desktop, and in place (the tests, or a
//! page that could not start its worker), where the engine runs a slice
//! per frame.

use crate::engine::Engine;
use crate::settings::Settings;
use crate::wire::{FromEngine, ToEngine};

/// Hands a file (its name and bytes) to the engine.
pub(crate) type Opener = Box<dyn Fn(&str, &[u8])>;

/// The app's end of the link.
pub(crate) enum Link {
    /// The engine in place, stepped from the app's frames.
    Local(Box<Engine>),
    #[cfg(not(target_arch = "wasm32"))]
    Thread(imp::Thread),
    #[cfg(target_arch = "wasm32")]
    Worker(imp::Worker),
}

impl Link {
    /// The engine in place.
    pub(crate) fn local() -> Self {
        Self::Local(Box::default())
    }

    /// The engine off the UI thread: a thread on the desktop, the page's
    /// worker in the browser (in place when the page has none).
    pub(crate) fn off_thread(ctx: &eframe::egui::Context) -> Self {
        #[cfg(not(target_arch = "wasm32"))]
        {
            Self::Thread(imp::Thread::spawn(ctx.clone()))
        }
        #[cfg(target_arch = "wasm32")]
        {
            match imp::Worker::from_page(ctx.clone()) {
                Some(w) => Self::Worker(w),
                None => {
                    crate::platform::log("mokey: no worker on the page; the work runs in place");
                    Self::local()
                }
            }
        }
    }

    pub(crate) fn send(&mut self, message: ToEngine) {
        match self {
            Self::Local(engine) => engine.receive(message),
            #[cfg(not(target_arch = "wasm32"))]
            Self::Thread(t) => t.send(message),
            #[cfg(target_arch = "wasm32")]
            Self::Worker(w) => w.send(&message),
        }
    }

    /// The replies that came in; in place, after working for `budget_ms`
    /// (infinite: until idle).
    pub(crate) fn poll(&mut self, budget_ms: f64) -> Vec<FromEngine> {
        match self {
            Self::Local(engine) => {
                engine.step(budget_ms);
                engine.take_replies()
            }
            #[cfg(not(target_arch = "wasm32"))]
            Self::Thread(t) => t.poll(),
            #[cfg(target_arch = "wasm32")]
            Self::Worker(w) => w.poll(),
        }
    }

    /// Where the link can take a file's bytes the moment they are read,
    /// before the app's next frame (the browser's worker; the app's own
    /// open follows and finds the file already read).
    pub(crate) fn early_opener(&self, settings: &Settings) -> Option<Opener> {
        match self {
            #[cfg(target_arch = "wasm32")]
            Self::Worker(w) => Some(w.opener(settings.clone())),
            _ => {
                let _ = settings;
                None
            }
        }
    }

    /// Whether work is under way in place.
    pub(crate) fn busy_in_place(&self) -> bool {
        matches!(self, Self::Local(engine) if engine.busy())
    }
}

#[cfg(not(target_arch = "wasm32"))]
mod imp {
    use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};

    use crate::engine::Engine;
    use crate::wire::{FromEngine, ToEngine};

    /// How long the thread works before it looks for a newer request.
    const SLICE_MS: f64 = 30.0;

    pub(crate) struct Thread {
        to: Sender<ToEngine>,
        from: Receiver<FromEngine>,
    }

    impl Thread {
        pub(crate) fn spawn(ctx: eframe::egui::Context) -> Self {
            let (to, inbox) = mpsc::channel::<ToEngine>();
            let (outbox, from) = mpsc::channel();
            std::thread::Builder::new()
                .name("mokey engine".to_owned())
                .spawn(move || {
                    let mut engine = Engine::default();
                    loop {
                        // Every message first: a newer one supersedes.
                        let message = if engine.busy() {
                            match inbox.try_recv() {
                                Ok(m) => Some(m),
                                Err(TryRecvError::Empty) => None,
                                Err(TryRecvError::Disconnected) => return,
                            }
                        } else {
                            match inbox.recv() {
                                Ok(m) => Some(m),
                                Err(_) => return, // The app has gone.
                            }
                        };
                        if let Some(m) = message {
                            engine.receive(m);
                            // Busy: read what else is waiting first. Idle
                            // (a take indexed at once): answer now.
                            if engine.busy() {
                                continue;
                            }
                        } else {
                            engine.step(SLICE_MS);
                        }
                        for reply in engine.take_replies() {
                            if outbox.send(reply).is_err() {
                                return;
                            }
                        }
                        ctx.request_repaint();
                    }
                })
                .expect("the OS starts a thread");
            Self { to, from }
        }

        pub(crate) fn send(&self, message: ToEngine) {
            // The thread ends only with the app.
            let _ = self.to.send(message);
        }

        pub(crate) fn poll(&self) -> Vec<FromEngine> {
            self.from.try_iter().collect()
        }
    }
}

#[cfg(target_arch = "wasm32")]
mod imp {
    use std::cell::RefCell;
    use std::rc::Rc;

    use wasm_bindgen::JsCast as _;
    use wasm_bindgen::prelude::{Closure, JsValue};

    use crate::platform;
    use crate::settings::Settings;
    use crate::wire::{self, FromEngine, ToEngine};

    /// The page's worker (`window.mokeyWorker`, started by `index.html`).
    pub(crate) struct Worker {
        worker: web_sys::Worker,
        inbox: Rc<RefCell<Vec<FromEngine>>>,
        _listener: Closure<dyn FnMut(web_sys::MessageEvent)>,
    }

    impl Worker {
        pub(crate) fn from_page(ctx: eframe::egui::Context) -> Option<Self> {
            let window = web_sys::window()?;
            let worker: web_sys::Worker = js_sys::Reflect::get(&window, &"mokeyWorker".into())
                .ok()?
                .dyn_into()
                .ok()?;
            let inbox = Rc::new(RefCell::new(Vec::new()));
            let into = Rc::clone(&inbox);
            let take = move |data: JsValue| match data.as_string().map(|j| wire::from_json(&j)) {
                Some(Ok(message)) => into.borrow_mut().push(message),
                Some(Err(e)) => platform::log(&format!("mokey: {e}")),
                None => platform::log("mokey: the worker sent something not text"),
            };
            // What it said before the app listened (`index.html` kept it),
            // then the listener, in the same turn: nothing falls between.
            if let Ok(early) = js_sys::Reflect::get(&window, &"mokeyEarly".into())
                && let Ok(early) = early.dyn_into::<js_sys::Array>()
            {
                early.iter().for_each(&take);
                early.set_length(0);
            }
            let listener = Closure::new(move |event: web_sys::MessageEvent| {
                take(event.data());
                ctx.request_repaint();
            });
            worker.set_onmessage(Some(listener.as_ref().unchecked_ref()));
            Some(Self {
                worker,
                inbox,
                _listener: listener,
            })
        }

        pub(crate) fn send(&self, message: &ToEngine) {
            post(&self.worker, message);
        }

        /// Posts a file's bytes to the worker the moment they are read.
        pub(crate) fn opener(&self, settings: Settings) -> super::Opener {
            let worker = self.worker.clone();
            Box::new(move |name: &str, bytes: &[u8]| {
                let message = ToEngine::Open {
                    name: name.to_owned(),
                    settings: settings.clone(),
                    bytes: bytes.to_vec(),
                };
                post(&worker, &message);
            })
        }

        pub(crate) fn poll(&self) -> Vec<FromEngine> {
            std::mem::take(&mut *self.inbox.borrow_mut())
        }
    }

    /// A message as the worker reads it: `{head: JSON, bytes?}`, a file's
    /// bytes transferred, not copied again.
    fn post(worker: &web_sys::Worker, message: &ToEngine) {
        let object = js_sys::Object::new();
        let set = |k: &str, v: &JsValue| js_sys::Reflect::set(&object, &k.into(), v).is_ok();
        let mut ok = set("head", &wire::to_json(message).into());
        let transfer = js_sys::Array::new();
        if let ToEngine::Open { bytes, .. } | ToEngine::Index { bytes, .. } = message {
            let array = js_sys::Uint8Array::from(bytes.as_slice());
            transfer.push(&array.buffer());
            ok &= set("bytes", &array);
        }
        if !ok
            || worker
                .post_message_with_transfer(&object, &transfer)
                .is_err()
        {
            platform::log("mokey: cannot reach the worker");
        }
    }
}
