// Render a Rerun web viewer page to PNG in headless Chromium (driven by puppeteer-core).
//
//   node tools/screenshot.mjs URL OUT.png [WIDTHxHEIGHT] [TIMEOUT_S] [SETTLE_S]
//
// The page is shot every few seconds; once two shots SETTLE_S apart are pixel-identical
// (the recording has loaded and the time cursor stopped), the last one is written to OUT.png.
// At TIMEOUT_S the latest shot is written anyway and the exit code is 2. WebGL2 comes from
// SwiftShader (no GPU needed). CHROMIUM overrides the browser path (default /usr/bin/chromium).
import { mkdtempSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import puppeteer from "puppeteer-core";

const [url, out, size = "1600x1000", timeoutArg = "900", settleArg = "20"] = process.argv.slice(2);
if (!url || !out) {
  console.error("usage: node tools/screenshot.mjs URL OUT.png [WIDTHxHEIGHT] [TIMEOUT_S] [SETTLE_S]");
  process.exit(64);
}
const [width, height] = size.split("x").map(Number);
const timeoutMs = Number(timeoutArg) * 1000;
const settleMs = Number(settleArg) * 1000;
const stepMs = Math.max(2000, Math.min(10000, settleMs / 2));
const profile = mkdtempSync(join(tmpdir(), "youbot-shot-"));

const browser = await puppeteer.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  protocolTimeout: 0,
  args: [
    "--headless=new",
    "--no-sandbox",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    `--user-data-dir=${profile}`,
    `--window-size=${width},${height}`,
  ],
});
let code = 0;
try {
  const page = await browser.newPage();
  await page.setViewport({ width, height, deviceScaleFactor: 1 });
  page.on("console", (m) => {
    if (m.type() === "error") console.error(`[page] ${m.text()}`);
  });
  await page.goto(url, { waitUntil: "load", timeout: timeoutMs });
  const start = Date.now();
  let last = null;
  let stableSince = null;
  for (;;) {
    await new Promise((r) => setTimeout(r, stepMs));
    const shot = Buffer.from(await page.screenshot({ type: "png" }));
    const now = Date.now();
    const same = last !== null && shot.equals(last);
    stableSince = same ? (stableSince ?? now - stepMs) : null;
    last = shot;
    const elapsed = ((now - start) / 1000).toFixed(0);
    if (stableSince !== null && now - stableSince >= settleMs) {
      console.error(`settled after ${elapsed} s`);
      break;
    }
    if (now - start > timeoutMs) {
      console.error(`not settled after ${elapsed} s: writing the latest shot`);
      code = 2;
      break;
    }
  }
  writeFileSync(out, last);
} finally {
  await browser.close();
  rmSync(profile, { recursive: true, force: true });
}
process.exit(code);
