// Mokey's engine in a Web Worker: the app's own wasm, instantiated here
// from the module the page compiled (the page posts it first), runs the
// segment-cost tables, searches and refinement while the page draws.
// Between slices of about 40 ms it yields, so a newer request is read and
// supersedes the one under way. No SharedArrayBuffer: any static host.
import init, { worker_message, worker_step } from "./pkg/mokey_app.js";

const waiting = [];
let ready = false;
let scheduled = false;
const tick = new MessageChannel();
tick.port1.onmessage = () => {
  scheduled = false;
  const out = worker_step(40);
  for (let i = 1; i < out.length; i++) self.postMessage(out[i]);
  if (out[0]) kick();
};
function kick() {
  if (!scheduled) {
    scheduled = true;
    tick.port2.postMessage(0);
  }
}
function take(data) {
  try {
    worker_message(data.head, data.bytes);
  } catch (e) {
    console.error("mokey worker:", e);
  }
  kick();
}
self.onmessage = async (event) => {
  if (event.data instanceof WebAssembly.Module) {
    const t0 = performance.now();
    await init({ module_or_path: event.data });
    console.log(`mokey timing: worker instantiated in ${(performance.now() - t0).toFixed(0)} ms`);
    ready = true;
    for (const data of waiting.splice(0)) take(data);
  } else if (ready) {
    take(event.data);
  } else {
    waiting.push(event.data);
  }
};
