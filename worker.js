// Mokey's engine in a Web Worker: the app's own wasm, instantiated here
// from the module the page compiled (the page posts it first), runs the
// segment-cost tables, searches and refinement while the page draws.
// Between slices of about 40 ms it yields, so a newer request is read and
// supersedes the one under way. No SharedArrayBuffer: any static host.
import init, { worker_message, worker_step, worker_warm } from "./pkg/mokey_app.js";

const waiting = [];
// The page's clock, for the start-up's "mokey timing" lines.
let origin = performance.timeOrigin;
const at = () => (performance.timeOrigin + performance.now() - origin).toFixed(0);
const note = (what) => console.log(`mokey timing: worker ${what} at ${at()} ms`);
let ready = false;
let scheduled = false;
const tick = new MessageChannel();
tick.port1.onmessage = () => {
  scheduled = false;
  const out = worker_step(40);
  for (let i = 1; i < out.length; i++) {
    if (!out[i].startsWith('{"Progress')) note(`sent ${out[i].slice(2, out[i].indexOf('"', 2))}`);
    self.postMessage(out[i]);
  }
  if (out[0]) kick();
};
function kick() {
  if (!scheduled) {
    scheduled = true;
    tick.port2.postMessage(0);
  }
}
function take(data) {
  note(`read ${data.head.slice(2, data.head.indexOf('"', 2))}`);
  try {
    worker_message(data.head, data.bytes);
  } catch (e) {
    console.error("mokey worker:", e);
  }
  kick();
}
// The page's first example (its bytes come with the module): the worker
// begins on it with the default settings while the app starts (the app's
// first request, unless the user's saved settings differ, which then
// supersede it).
function warm(example) {
  note(`began on ${example.name}`);
  worker_warm(example.name, example.bytes);
  kick();
}
// When this script ran, on the page's clock once the page says what that is.
const loadedAt = performance.timeOrigin + performance.now();
self.onmessage = async (event) => {
  if (event.data && event.data.module instanceof WebAssembly.Module) {
    origin = event.data.origin ?? origin;
    console.log(`mokey timing: worker loaded at ${(loadedAt - origin).toFixed(0)} ms`);
    note("has the module");
    await init({ module_or_path: event.data.module });
    note("instantiated");
    if (event.data.example) warm(event.data.example);
    ready = true;
    for (const data of waiting.splice(0)) take(data);
  } else if (ready) {
    take(event.data);
  } else {
    waiting.push(event.data);
  }
};
