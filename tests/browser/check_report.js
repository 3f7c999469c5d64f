// node check_report.js URL STEP: open a segue report, drive its player, print what was drawn as JSON.
"use strict";
const { main } = require("./common");
const [url, step] = process.argv.slice(2);

main(async (page) => {
  await page.goto(url);
  await page.waitForFunction(() => window.seguePlayer !== undefined);
  const started = await page.evaluate(() => window.seguePlayer.frame());
  await page.click("#segue-play");
  await page.waitForTimeout(700);
  const whilePlaying = await page.evaluate(() => ({ playing: window.seguePlayer.playing(), frame: window.seguePlayer.frame() }));
  await page.click("#segue-play");
  const paused = await page.evaluate(() => window.seguePlayer.playing());
  await page.locator("#segue-slider").fill("3");
  const sliderFrame = await page.evaluate(() => window.seguePlayer.frame());
  const drawn = await page.evaluate((wanted) => {
    const player = window.seguePlayer;
    player.setFrame(wanted);
    const context = document.getElementById("segue-canvas").getContext("2d");
    const motions = [];
    for (let index = 0; index < player.count(); index += 1) {
      const points = player.drawn(index);
      motions.push({
        frame: player.frameOf(index),
        points: points,
        // the darkest of the 3x3 pixels around each drawn point (luminance 0-255)
        darkest: points.map(([x, y]) => {
          const data = context.getImageData(Math.round(x) - 1, Math.round(y) - 1, 3, 3).data;
          let least = 255;
          for (let k = 0; k < data.length; k += 4) {
            least = Math.min(least, 0.299 * data[k] + 0.587 * data[k + 1] + 0.114 * data[k + 2]);
          }
          return least;
        }),
      });
    }
    return { step: player.frame(), steps: player.steps(), camera: player.camera(), motions: motions,
             label: document.getElementById("segue-frame").textContent };
  }, Number(step));
  await page.evaluate(() => window.seguePlayer.setView("three-quarter"));
  const quarter = await page.evaluate(() => ({ camera: window.seguePlayer.camera(), points: window.seguePlayer.drawn(0) }));
  return { started, whilePlaying, paused, sliderFrame, drawn, quarter };
});
