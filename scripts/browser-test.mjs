// The real browser test (issue 5): Debian's chromium, driven by
// playwright-core, against the served release build. The page must open
// with the bundled walk computed (the title names it), then a fixture TRC
// dropped on the canvas must load (the title names that file, its frame
// count and its key-frame count), and a screenshot is kept.
//
//   node scripts/browser-test.mjs URL FIXTURE.trc SHOT.png
import { readFileSync } from "node:fs";
import { basename } from "node:path";
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);
const { chromium } = require(process.env.PLAYWRIGHT_CORE || "playwright-core");

const [url, fixture, shot] = process.argv.slice(2);
const started = Date.now();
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

await page.goto(url);
try {
  await page.waitForFunction(() => document.title.includes("key frames"), null, { timeout: 120000 });
} catch {
  fail(`the page never showed a computed motion; title: ${await page.title()}`);
}
const firstFrameMs = Date.now() - started;
console.log(`first motion computed after ${firstFrameMs} ms: ${await page.title()}`);

const name = basename(fixture);
// Base64: an array of numbers this long takes seconds to pass in.
const b64 = readFileSync(fixture).toString("base64");
await page.evaluate(
  ({ name, b64 }) => {
    const canvas = document.getElementById("mokey_canvas");
    const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const file = new File([bytes], name, { type: "text/plain" });
    const data = new DataTransfer();
    data.items.add(file);
    const at = { clientX: 640, clientY: 400, bubbles: true, cancelable: true, dataTransfer: data };
    canvas.dispatchEvent(new DragEvent("dragenter", at));
    canvas.dispatchEvent(new DragEvent("dragover", at));
    canvas.dispatchEvent(new DragEvent("drop", at));
  },
  { name, b64 },
);
const dropped = Date.now();
try {
  await page.waitForFunction(
    (name) => document.title.includes(name) && document.title.includes("key frames"),
    name,
    { timeout: 120000 },
  );
} catch {
  fail(`the dropped ${name} never loaded; title: ${await page.title()}`);
}
const title = await page.title();
console.log(`after the drop, computed in ${Date.now() - dropped} ms: ${title}`);
if (!/\d+ frames, \d+ key frames/.test(title)) fail(`the title does not give frames and key frames: ${title}`);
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
await browser.close();
