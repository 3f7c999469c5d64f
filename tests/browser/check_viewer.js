// node check_viewer.js URL: open segue's viser viewer, wait until it is connected, print what it loaded as JSON.
"use strict";
const { main } = require("./common");
const [url] = process.argv.slice(2);

main(async (page) => {
  await page.goto(url);
  await page.getByText("Connected").first().waitFor({ timeout: 30000 });
  await page.getByText("side by side").first().waitFor({ timeout: 30000 });
  return { title: await page.title() };
});
