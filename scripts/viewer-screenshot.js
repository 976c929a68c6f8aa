// Loads a page in headless Chromium (Debian's, software GL), waits, and saves a screenshot.
// usage: node viewer-screenshot.js URL OUT.png WAIT_MS
const { chromium } = require('playwright-core');

(async () => {
  const [url, out, waitMs] = process.argv.slice(2);
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: [
      '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--disable-quic',
      '--no-first-run', '--disable-background-networking', '--disable-component-update',
      '--disable-sync',
    ],
  });
  const page = await browser.newPage({ viewport: { width: 1600, height: 1000 } });
  await page.goto(url);
  // The viewer is a WebAssembly application that loads the recording over gRPC; give it time.
  await page.waitForTimeout(Number(waitMs));
  await page.screenshot({ path: out });
  await browser.close();
})().catch((e) => {
  console.error(e);
  process.exit(1);
});
