// tests/web/charts.mjs — the charts as drawn, for the browser checks: the page's own
// plots.js module (the same instance the views use) gets its Chart.draw wrapped to note
// each chart (window.hilCharts) and count its draws (window.hilDraws).
export async function hookCharts(page) {
  await page.evaluate(async () => {
    const { Chart } = await import('/plots.js');
    if (Chart.prototype.drawUnhooked) return;
    Chart.prototype.drawUnhooked = Chart.prototype.draw;
    Chart.prototype.draw = function (x, ys) {
      this.drawUnhooked(x, ys);
      (window.hilCharts ||= new Set()).add(this);
      (window.hilDraws ||= new Map()).set(this, ((window.hilDraws.get(this)) || 0) + 1);
    };
  });
}
