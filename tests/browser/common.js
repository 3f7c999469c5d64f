// Shared by the browser checks: launch Debian's Chromium headless with a fresh profile, offline-minded flags.
"use strict";
const fs = require("fs");
const os = require("os");
const path = require("path");
const { chromium } = require("playwright-core");

const FLAGS = [
  "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--no-first-run",
  "--disable-component-update", "--disable-sync",
];

async function withPage(run) {
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), "segue-chromium-"));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.SEGUE_CHROMIUM || "/usr/bin/chromium",
    headless: true,
    args: FLAGS,
    viewport: { width: 1200, height: 900 },
  });
  const log = { errors: [], requests: [], websockets: [] };
  try {
    const page = await context.newPage();
    page.on("console", (message) => { if (message.type() === "error") { log.errors.push(message.text()); } });
    page.on("pageerror", (error) => log.errors.push(String(error)));
    page.on("request", (request) => log.requests.push(request.url()));
    page.on("websocket", (socket) => log.websockets.push(socket.url()));
    const result = await run(page);
    return Object.assign(log, result);
  } finally {
    await context.close();
    fs.rmSync(profile, { recursive: true, force: true });
  }
}

function main(run) {
  withPage(run).then(
    (result) => { process.stdout.write(JSON.stringify(result)); },
    (error) => { process.stderr.write(String(error && error.stack || error) + "\n"); process.exit(1); },
  );
}

module.exports = { main };
