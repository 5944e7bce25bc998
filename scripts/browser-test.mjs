// The real browser test (issues 5, 26): Debian's chromium, driven by
// playwright-core, against the served release build. The page must open
// with the bundled walk computed (the title names it), then each file
// dropped on the canvas must load (the title names that file, its frame
// count and its key-frame count), and a screenshot is kept. It prints the
// time from navigation to the first motion, where the start-up went (the
// page's "mokey timing" lines), each drop's time to its key frames, and
// the page's frame interval (requestAnimationFrame) while the engine
// works against the one while it does not, and the same ratio for a page
// that only clears a WebGL canvas while a worker computes (the machine's
// own share of it).
//
//   node scripts/browser-test.mjs URL SHOT.png FILE...
import { readFileSync } from "node:fs";
import { basename } from "node:path";
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);
const { chromium } = require(process.env.PLAYWRIGHT_CORE || "playwright-core");

const [url, shot, ...files] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--no-sandbox"],
});
const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
const logs = [];
page.on("console", (m) => logs.push(`${m.type()}: ${m.text()}`));
page.on("pageerror", (e) => logs.push(`pageerror: ${e.message}`));

function fail(message) {
  console.error(message);
  console.error(logs.slice(-30).join("\n"));
  process.exit(1);
}

// The page's frames, from the first: requestAnimationFrame's timestamps.
await page.addInitScript(() => {
  window.__frames = [];
  const loop = (t) => {
    window.__frames.push(t);
    requestAnimationFrame(loop);
  };
  requestAnimationFrame(loop);
});
await page.goto(url);
try {
  await page.waitForFunction(() => document.title.includes("key frames"), null, { timeout: 120000, polling: 10 });
} catch {
  fail(`the page never showed a computed motion; title: ${await page.title()}`);
}
const firstMs = await page.evaluate(() => performance.now());
console.log(`first motion ${firstMs.toFixed(0)} ms after navigation: ${await page.title()}`);
for (const line of logs.filter((l) => l.includes("mokey timing"))) console.log(`  ${line}`);

const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  return s.length ? s[Math.floor(s.length / 2)] : NaN;
};
// Frame intervals (ms) between two page times.
const intervals = (from, to) =>
  page.evaluate(
    ({ from, to }) => {
      const f = window.__frames.filter((t) => t >= from && t <= to);
      return f.slice(1).map((t, i) => t - f[i]);
    },
    { from, to },
  );

for (const fixture of files) {
  await drop(fixture);
}

async function drop(fixture) {
  const name = basename(fixture);
  // Idle first: the motion playing, no work under way.
  const idleFrom = await page.evaluate(() => performance.now());
  await page.waitForTimeout(1500);
  const idleTo = await page.evaluate(() => performance.now());
  // Base64: an array of numbers this long takes seconds to pass in.
  const b64 = readFileSync(fixture).toString("base64");
  const droppedAt = await page.evaluate(
    ({ name, b64 }) => {
      const canvas = document.getElementById("mokey_canvas");
      const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
      const file = new File([bytes], name, { type: "text/plain" });
      const data = new DataTransfer();
      data.items.add(file);
      const at = { clientX: 640, clientY: 400, bubbles: true, cancelable: true, dataTransfer: data };
      canvas.dispatchEvent(new DragEvent("dragenter", at));
      canvas.dispatchEvent(new DragEvent("dragover", at));
      const t = performance.now();
      canvas.dispatchEvent(new DragEvent("drop", at));
      return t;
    },
    { name, b64 },
  );
  try {
    await page.waitForFunction(
      (name) => document.title.includes(name) && document.title.includes("key frames"),
      name,
      { timeout: 120000, polling: 10 },
    );
  } catch {
    fail(`the dropped ${name} never loaded; title: ${await page.title()}`);
  }
  const doneAt = await page.evaluate(() => performance.now());
  const title = await page.title();
  const idle = median(await intervals(idleFrom, idleTo));
  const busy = median(await intervals(droppedAt, doneAt));
  console.log(`drop of ${name}: key frames after ${(doneAt - droppedAt).toFixed(0)} ms: ${title}`);
  console.log(`  frame interval: median ${busy.toFixed(1)} ms while computing, ${idle.toFixed(1)} ms idle (${(busy / idle).toFixed(2)}×)`);
  for (const line of logs.filter((l) => l.includes("mokey timing") && l.includes(name))) {
    console.log(`  ${line}`);
  }
  // While the engine works (from the request to its answer, the page's
  // clock): the page must keep drawing.
  const asked = logs.filter((l) => l.includes(`timing: ${name} asked at`)).at(-1);
  const m = asked && asked.match(/asked at (\d+) ms.* at (\d+) ms$/);
  if (m) {
    const [from, to] = [Number(m[1]), Number(m[2])];
    const working = median(await intervals(from, to));
    if (Number.isNaN(working)) {
      // Answered within a frame or two: no interval lies inside.
      console.log(`  frame interval while the engine works: none (answered in ${(to - from).toFixed(0)} ms, within two frames)`);
    } else {
      console.log(`  frame interval while the engine works: median ${working.toFixed(1)} ms (${(working / idle).toFixed(2)}× idle)`);
    }
  }
  if (!/\d+ frames, \d+ key frames/.test(title)) fail(`the title does not give frames and key frames: ${title}`);
}
// Let a few frames draw, then keep what the page shows.
await page.waitForTimeout(1500);
await page.screenshot({ path: shot });
console.log(`screenshot: ${shot}`);
// The side-by-side view (its toggle sits at the same place in the menu bar
// at this window size), for the record.
await page.mouse.click(425, 12);
await page.waitForTimeout(1000);
const side = shot.replace(/\.png$/, "-side-by-side.png");
await page.screenshot({ path: side });
console.log(`screenshot: ${side}`);
const status = logs.filter((l) => l.includes("mokey status"));
console.log(`status lines on the console: ${status.length}; last: ${status.at(-1)}`);

// The machine's own share: a page that only clears a WebGL canvas each
// frame, idle and then with a worker computing (a busy loop), the same
// median, with the app's page closed. On the 2-core VM with the software
// GPU this was 1.0x in most runs and 2.0x in some: what a busy core costs
// a page that draws almost nothing, beside the app's ratio above.
await page.close();
const control = await browser.newPage({ viewport: { width: 1280, height: 800 } });
await control.setContent(`<canvas id=c width=1280 height=800></canvas><script>
const gl = document.getElementById("c").getContext("webgl2");
window.__frames = [];
let k = 0;
const loop = (t) => { window.__frames.push(t); k++; gl.clearColor((k % 60) / 60, 0.2, 0.3, 1); gl.clear(gl.COLOR_BUFFER_BIT); requestAnimationFrame(loop); };
requestAnimationFrame(loop);
window.busy = () => new Worker(URL.createObjectURL(new Blob(["let x = 0; for (;;) x += Math.sqrt(x + 1);"])));
</script>`);
const controlMedian = async (ms) => {
  const from = await control.evaluate(() => performance.now());
  await control.waitForTimeout(ms);
  return median(await control.evaluate((from) => {
    const f = window.__frames.filter((t) => t >= from);
    return f.slice(1).map((t, i) => t - f[i]);
  }, from));
};
await control.waitForTimeout(1000);
const calm = await controlMedian(3000);
await control.evaluate(() => window.busy());
const loaded = await controlMedian(3000);
console.log(`control: a page that only clears a WebGL canvas, median frame interval ${calm.toFixed(1)} ms idle, ${loaded.toFixed(1)} ms while a worker computes (${(loaded / calm).toFixed(2)}×)`);
await browser.close();
