// Loads a --debug viewer (index.html, from the file system) in headless Chromium, checks that it
// shows frame 0 with every panel loaded, steps to frame 10 with the arrow key, and screenshots the
// composite panel. Prints one JSON object; the C++ test judges it and compares the screenshot
// with frames/00010_composite.png.
//   node tests/viewer/check_viewer.mjs DEBUG_DIR SCREENSHOT.png [PAGE.png]
import { chromium } from "playwright-core";
import path from "node:path";
import { pathToFileURL } from "node:url";

const [dir, shot, full] = process.argv.slice(2);  // full: optional whole-page screenshot
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--allow-file-access-from-files"],
});
const out = { console_errors: [], page_errors: [] };
try {
  const page = await browser.newPage({ viewport: { width: 1800, height: 1200 }, deviceScaleFactor: 1 });
  page.on("console", (m) => { if (m.type() === "error") out.console_errors.push(m.text()); });
  page.on("pageerror", (e) => out.page_errors.push(String(e)));
  // A load the page itself superseded (the next frame's src set before the last arrived) is
  // aborted, not failed; anything else (a missing file) counts.
  page.on("requestfailed", (r) => {
    const why = r.failure() ? r.failure().errorText : "";
    if (why !== "net::ERR_ABORTED") out.console_errors.push("failed to load " + r.url() + " (" + why + ")");
  });
  await page.goto(pathToFileURL(path.resolve(dir, "index.html")).href, { waitUntil: "load" });
  const state = () => page.evaluate(() => ({
    frame: document.getElementById("frame").textContent,
    count: document.getElementById("count").textContent,
    panels: [...document.querySelectorAll("#panels img")].map((i) => ({
      id: i.id, src: i.getAttribute("src"), loaded: i.complete && i.naturalWidth > 0 })),
    floor_plot: (() => { const c = document.getElementById("plot-floor");
                         return c ? { shown: !c.hidden, title: c.title } : null; })(),
  }));
  const waitImages = () => page.waitForFunction(() =>
    [...document.querySelectorAll("#panels img")].every((i) => i.complete && i.naturalWidth > 0), null, { timeout: 10000 });
  await waitImages();
  out.first = await state();
  for (let k = 0; k < 10; ++k) await page.keyboard.press("ArrowRight");
  await waitImages();
  out.stepped = await state();
  await page.locator("#panel-composite").screenshot({ path: shot });
  if (full) await page.screenshot({ path: full, fullPage: true });
} catch (e) {
  out.page_errors.push("driver: " + String(e));
} finally {
  await browser.close();
}
console.log(JSON.stringify(out));
