#!/usr/bin/env node
// late_live.mjs — a live view opened late in a long run shows the run from its start.
// The live stream's ring holds about the last 80 s of rows; the page puts the rows so
// far from the store beneath it. Slow (it waits 100 s into a real-time run), so it is
// not part of `make test`: `make test-web-late` runs it.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { check, summary, request, sleep, startServer } from '../api/lib.mjs';

const WAIT_S = Number(process.env.LATE_LIVE_WAIT_S || 100);

async function main() {
  const srv = await startServer({ args: [] });
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'hilbench-chromium-'));
  let browser = null;
  try {
    const r = await request(srv.base, { method: 'POST', path: '/api/experiments',
      body: { scenario: 'hover', board: 'none', mode: 'realtime', duration_s: WAIT_S + 60, rate_hz: 250 } });
    check(r.status === 201, 'a long real-time run started', r.status);
    await sleep(WAIT_S * 1000);
    browser = await chromium.launchPersistentContext(userDataDir, {
      executablePath: '/usr/bin/chromium', headless: true,
      args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
        '--disable-component-update', '--disable-sync', '--no-first-run'],
    });
    const page = await browser.newPage();
    await page.goto(`${srv.base}/`);
    await page.evaluate(async () => { // note each chart as drawn (as browser_test.mjs)
      const { Chart } = await import('/plots.js');
      Chart.prototype.drawUnhooked = Chart.prototype.draw;
      Chart.prototype.draw = function (x, ys) { this.drawUnhooked(x, ys); (window.hilCharts ||= new Set()).add(this); };
    });
    await page.goto(`${srv.base}/#/live/${r.json.id}`);
    await sleep(4000);
    const charts = await page.evaluate(() => [...(window.hilCharts || [])].filter(c => c.card.isConnected && c.u)
      .map(c => ({ title: c.card.dataset.plot, first: c.u.data[0][0], last: c.u.data[0][c.u.data[0].length - 1] })));
    check(charts.length >= 4, `the live plots are drawn (${charts.length})`);
    for (const c of charts)
      check(c.first < 1 && c.last > WAIT_S - 5, `${c.title}: from t = ${c.first} s to ${c.last} s, the run from its start`);
    await request(srv.base, { method: 'POST', path: `/api/experiments/${r.json.id}/stop`, body: {} });
  } catch (err) {
    check(false, 'no exception', err.stack);
  } finally {
    if (browser) await browser.close().catch(() => {});
    await srv.stop();
    fs.rmSync(srv.dir, { recursive: true, force: true });
    fs.rmSync(userDataDir, { recursive: true, force: true });
  }
  return summary();
}

process.exitCode = await main();
