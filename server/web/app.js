/* app.js — the web page of roughgasd, over the JSON API only (docs/API.md).
 *
 * The daemon renders every page as plain HTML tables (server/web.c); this script enhances them:
 * the job filters without a reload, live progress of running jobs and sweeps, the charts
 * (Debian's dygraphs: curves on a log N axis with error bands from the `_se` twins, the
 * distributions, the stationary values of a sweep vs β with GS lines and simulation points with
 * error bars), and the submit form, which shows the daemon's error next to the field it names.
 * Every request carries `Authorization: Bearer <token>` once a token is stored; a 401 asks for
 * one and retries. POSTs send `Content-Type: application/json`. */
(function () {
  'use strict';

  const TOKEN_KEY = 'roughgas.token';
  /* The page's view, and the state's quantities from the daemon's table (set by start()). */
  let view = null, Q = [], STATE_Q = [];
  const symbol = name => (Q.find(q => q.name === name) || {}).symbol || name;

  /* ---- the API ---- */

  let tokenWait = null;
  function askToken(why) {
    if (tokenWait) return tokenWait;
    const box = document.getElementById('token-box');
    box.hidden = false;
    document.getElementById('token-error').textContent = why || '';
    tokenWait = new Promise(resolve => {
      document.getElementById('token-form').onsubmit = ev => {
        ev.preventDefault();
        const v = document.getElementById('token-input').value.trim();
        if (!v) return;
        localStorage.setItem(TOKEN_KEY, v);
        box.hidden = true;
        tokenWait = null;
        resolve();
      };
    });
    document.getElementById('token-input').focus();
    return tokenWait;
  }

  /* {status, ok, data (parsed JSON or null), text}. */
  async function api(path, opts) {
    opts = opts || {};
    for (;;) {
      const headers = { Accept: opts.accept || 'application/json' };
      const token = localStorage.getItem(TOKEN_KEY);
      if (token) headers.Authorization = 'Bearer ' + token;
      let body;
      if (opts.json !== undefined) {
        headers['Content-Type'] = 'application/json';
        body = JSON.stringify(opts.json);
      }
      const r = await fetch(path, { method: opts.method || 'GET', headers, body,
                                    credentials: 'same-origin', cache: 'no-store' });
      if (r.status === 401) {
        await askToken(token ? 'the daemon refused this token; another one?' : '');
        continue;
      }
      const text = await r.text();
      let data = null;
      try { data = JSON.parse(text); } catch (e) { /* not JSON */ }
      return { status: r.status, ok: r.ok, data, text };
    }
  }

  /* ---- small DOM helpers ---- */

  function el(tag, attrs, ...kids) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v === null || v === undefined) continue;
      if (k === 'class') e.className = v; else e.setAttribute(k, v);
    }
    for (const k of kids) e.append(k instanceof Node ? k : String(k));
    return e;
  }
  const fmt = v => (typeof v === 'number' && isFinite(v)) ?
    (Number.isInteger(v) ? String(v) : String(Number(v.toPrecision(6)))) : '—';
  function utc(t) {
    if (typeof t !== 'number') return '—';
    return new Date(t * 1000).toISOString().slice(0, 19).replace('T', ' ');
  }
  const labelOf = job => job.label || (job.params && job.params.label) || '';

  function stateCell(job) {
    const td = el('td', { class: 'state s-' + job.state }, job.state);
    if (job.state === 'running') {
      td.append(' ', el('progress', { max: 1, value: job.progress.toFixed(4) }),
                ' ' + Math.round(100 * job.progress) + ' %');
      if (typeof job.eta_seconds === 'number') td.append(', ETA ' + Math.round(job.eta_seconds) + ' s');
    }
    if (job.error && job.error.code !== job.state) /* not "cancelled cancelled" */
      td.append(' ', el('span', { class: 'err' }, job.error.code));
    return td;
  }

  /* The same row as web.c's job_row. */
  function jobRow(job) {
    const p = job.params || {};
    const links = el('td', { class: 'links' }, el('a', { href: '/v1/jobs/' + job.id }, 'JSON'));
    if (job.state === 'succeeded')
      links.append(' ', el('a', { href: '/v1/jobs/' + job.id + '/result' }, 'result'), ' ',
                   el('a', { href: '/v1/jobs/' + job.id + '/curves?format=csv' }, 'CSV'));
    const tr = el('tr', { 'data-id': job.id, 'data-state': job.state },
                  el('td', {}, el('a', { href: '/jobs/' + job.id }, job.id)),
                  el('td', {}, job.kind), stateCell(job));
    for (const k of ['alpha', 'beta', 'kappa', 'collisions', 'particles'])
      tr.append(el('td', { class: 'num' }, fmt(p[k])));
    tr.append(el('td', {}, labelOf(job)), el('td', {}, utc(job.created_at)), links);
    return tr;
  }

  /* ---- charts (dygraphs) ---- */

  /* Simulation points with vertical error bars (a dygraphs plotter: the library's own bands
   * join neighbouring points, which isolated points have none of). */
  function errorBarPlotter(e) {
    const ctx = e.drawingContext, area = e.plotArea;
    ctx.strokeStyle = e.color;
    ctx.fillStyle = e.color;
    ctx.lineWidth = 1.2;
    for (const p of e.points) {
      if (p.yval === null || isNaN(p.canvasy)) continue;
      const top = isNaN(p.y_top) ? p.canvasy : area.h * p.y_top + area.y;
      const bot = isNaN(p.y_bottom) ? p.canvasy : area.h * p.y_bottom + area.y;
      ctx.beginPath();
      ctx.moveTo(p.canvasx, top); ctx.lineTo(p.canvasx, bot);
      ctx.moveTo(p.canvasx - 3, top); ctx.lineTo(p.canvasx + 3, top);
      ctx.moveTo(p.canvasx - 3, bot); ctx.lineTo(p.canvasx + 3, bot);
      ctx.stroke();
      ctx.beginPath();
      ctx.arc(p.canvasx, p.canvasy, 3, 0, 2 * Math.PI);
      ctx.fill();
    }
  }

  /* Axis labels: 4 significant digits, exponents only for the very small and large. */
  const tick = v => {
    const a = Math.abs(v);
    return a !== 0 && (a < 1e-3 || a >= 1e5) ? v.toExponential(1) : String(Number(v.toPrecision(4)));
  };
  /* A log y axis's ticks: powers of ten only, every k-th decade so that labels stay ~30 px
   * apart (dygraphs' own log ticks crowd 5e-4, 4e-5, … into one another over many decades). */
  const decades = (min, max, pixels) => {
    if (!(min > 0 && max > min)) return [];
    const lo = Math.ceil(Math.log10(min) - 1e-9), hi = Math.floor(Math.log10(max) + 1e-9);
    const k = Math.max(1, Math.ceil((hi - lo + 1) / Math.max(2, Math.floor(pixels / 30))));
    const ticks = [];
    for (let e = hi; e >= lo; e -= k)
      ticks.push({ v: Math.pow(10, e), label: e >= -3 && e <= 4 ? String(Number(Math.pow(10, e).toPrecision(1))) : '1e' + e });
    return ticks;
  };
  const logY = { logscale: true, yRangePad: 10, axes: { y: { ticker: decades } } };
  /* [lo, hi] of every value and bar end in rows, padded by 6 % (in log space for a log axis). */
  function extent(rows, log) {
    let lo = Infinity, hi = -Infinity;
    for (const r of rows)
      for (const c of r.slice(1))
        for (const v of (Array.isArray(c) ? c : [c]))
          if (isNum(v) && (!log || v > 0)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    if (!(lo <= hi)) return null;
    if (log) {
      const f = Math.pow(hi / lo || 10, 0.06) || 1.1;
      return [lo / f, hi * f];
    }
    const pad = (hi - lo) * 0.06 || Math.abs(hi) * 0.06 || 1;
    return [lo - pad, hi + pad];
  }

  const PALETTE = ['#1f5f9e', '#c0392b', '#2e7d32', '#8e44ad', '#b26a00', '#16a085', '#555'];
  const charts = {};
  /* A titled chart in container; rows [[x, v or [lo, v, hi], …]…]; id keys it for redraws. */
  function chart(container, id, title, labels, rows, options, note) {
    if (charts[id]) {
      charts[id].updateOptions(Object.assign({ file: rows }, options || {}));
      return charts[id];
    }
    const box = el('div', { class: 'chart-box', id: 'box-' + id }, el('h3', {}, title));
    const div = el('div', { class: 'chart', id: 'chart-' + id });
    const legend = el('div', { class: 'chart-legend' });
    box.append(div, legend);
    if (note) box.append(el('div', { class: 'chart-note' }, note));
    container.append(box);
    charts[id] = new Dygraph(div, rows, Object.assign({
      labels, labelsDiv: legend, legend: 'always', labelsSeparateLines: false,
      strokeWidth: 1.5, fillAlpha: 0.2, animatedZooms: false, yAxisLabelWidth: 64,
      axisLabelFormatter: tick,
      colors: PALETTE,
    }, options || {}));
    return charts[id];
  }

  const isNum = v => typeof v === 'number' && isFinite(v);
  /* A value of a series: [lo, v, hi] when the chart has bars, v otherwise; null when missing. */
  function point(v, se, bars, positive) {
    if (!isNum(v) || (positive && v <= 0)) return null;
    if (!bars) return v;
    const e = isNum(se) ? se : 0;
    return [positive ? Math.max(v - e, v * 1e-3) : v - e, v, v + e];
  }

  /* A job's curves vs N on a log axis (N = 0 is left out), with error bands where the
   * document has the `_se` twin. */
  function drawCurves(container, c) {
    const idx = (c.N || []).map((n, i) => i).filter(i => c.N[i] > 0);
    /* Smooth spheres: θ grows without bound (and turns null past a double), ln θ does not. */
    const smooth = Array.isArray(c.ln_theta) && c.ln_theta.some(isNum);
    const groups = [
      smooth ? { id: 'theta', title: 'ln θ (smooth spheres: θ grows without bound)', names: ['ln_theta'] }
             : { id: 'theta', title: 'θ = T_r/T_t', names: ['theta'] },
      { id: 'cumulants', title: 'cumulants', names: ['a20', 'a02', 'a11', 'a00_1'] },
      { id: 'temperatures', title: 'temperatures T_t, T_r (log scale)', names: ['T_t', 'T_r'],
        positive: true, opts: logY },
    ];
    let drawn = 0;
    for (const g of groups) {
      const names = g.names.filter(n => Array.isArray(c[n]) && c[n].some(isNum));
      if (names.length === 0) continue;
      const bars = names.some(n => Array.isArray(c[n + '_se']));
      const rows = idx.map(i => [c.N[i], ...names.map(n =>
        point(c[n][i], bars && c[n + '_se'] ? c[n + '_se'][i] : 0, bars, g.positive))]);
      chart(container, 'curve-' + g.id, g.title, ['N', ...names.map(symbol)], rows,
            Object.assign({ customBars: bars, xlabel: 'N (collisions per particle, log scale)' },
                          g.opts || {}, { axes: Object.assign({ x: { logscale: true } },
                                                             (g.opts || {}).axes) }),
            bars ? 'bands: ± one standard error across replicas' : null);
      drawn++;
    }
    if (!drawn) container.append(el('p', {}, 'This document has no curves.'));
  }

  /* φ_c(c) and φ_w(w): the GS marginals of a theory job, the histograms of a simulation (with
   * their errors), on a log y axis for the tails. */
  function drawDistributions(container, d) {
    let drawn = 0;
    for (const v of ['c', 'w']) {
      const series = [];
      for (const [src, name] of [[d.distributions, 'GS'], [d.histograms, 'simulation']]) {
        if (src && Array.isArray(src[v]) && Array.isArray(src['phi_' + v]))
          series.push({ name, x: src[v], y: src['phi_' + v], se: src['phi_' + v + '_se'] });
      }
      if (series.length === 0) continue;
      const bars = series.some(s => Array.isArray(s.se));
      const xs = [...new Set(series.flatMap(s => s.x))].sort((a, b) => a - b);
      const rows = xs.map(x => [x, ...series.map(s => {
        const i = s.x.indexOf(x);
        return i < 0 ? null : point(s.y[i], s.se ? s.se[i] : 0, bars, true);
      })]);
      chart(container, 'dist-' + v, 'φ_' + v + '(' + v + ')', [v, ...series.map(s => s.name)], rows,
            Object.assign({ customBars: bars, connectSeparatedPoints: true,
                            xlabel: v === 'c' ? 'c = |v − u| / √(2T_t)' : 'w = |ω| / √(2T_r/I)' },
                          logY));
      drawn++;
    }
    if (!drawn) container.append(el('p', {}, 'This document has no distributions.'));
  }

  /* ---- the views ---- */

  async function jobView() {
    const id = view.dataset.id;
    let state = view.dataset.state;
    if (state === 'queued' || state === 'running') {
      /* Live progress; the page reloads once the job has ended, to show its result. */
      const tick = async () => {
        const r = await api('/v1/jobs/' + id);
        if (!r.ok || !r.data) return setTimeout(tick, 3000);
        if (r.data.state !== state && ['succeeded', 'failed', 'cancelled'].includes(r.data.state))
          return location.reload();
        state = r.data.state;
        document.querySelector('#job-state td.state').replaceWith(stateCell(r.data));
        setTimeout(tick, 1000);
      };
      setTimeout(tick, 1000);
      return;
    }
    if (state !== 'succeeded') return;
    const [curves, dists] = await Promise.all([api('/v1/jobs/' + id + '/curves'),
                                               api('/v1/jobs/' + id + '/distributions')]);
    if (curves.ok) drawCurves(document.getElementById('curve-charts'), curves.data);
    if (dists.ok) drawDistributions(document.getElementById('dist-charts'), dists.data);
  }

  /* A tidy step for about n intervals over span. */
  function niceStep(span, n) {
    const raw = span / n, p = Math.pow(10, Math.floor(Math.log10(raw)));
    for (const m of [1, 2, 2.5, 5, 10]) if (m * p >= raw) return m * p;
    return 10 * p;
  }

  const sleep = ms => new Promise(res => setTimeout(res, ms));

  /* The stationary state of one theory job (submitted, or found in the cache), or null. */
  async function theoryPoint(body) {
    let r = await api('/v1/jobs', { method: 'POST', json: body });
    for (let i = 0; r.ok && !r.data.result && ['queued', 'running'].includes(r.data.state) && i < 100; i++) {
      await sleep(300);
      r = await api('/v1/jobs/' + r.data.id);
    }
    if (!r.ok) return null;
    if (r.data.result) return r.data.result.stationary;
    if (r.data.state !== 'succeeded') return null;
    const res = await api('/v1/jobs/' + r.data.id + '/result');
    return res.ok ? res.data.stationary : null;
  }

  /* The GS lines beside a simulation sweep: theory jobs at the sweep's α, κ and θ₀ over its β
   * range, one POST /v1/jobs each (a millisecond of work the first time, a cache hit with the
   * result after it; no sweep is created, so viewing the page adds nothing to the sweep list).
   * Resolves to {points: [{alpha, beta, stationary}…], jobs}, or null. */
  async function theoryLine(sweep) {
    const req = sweep.request || {};
    const alphas = [...new Set(sweep.points.map(p => p.alpha))];
    const betas = sweep.points.map(p => p.beta);
    const lo = Math.max(Math.min(...betas), -0.98), hi = Math.max(...betas);
    let grid = [hi];
    if (hi - lo > 1e-9) {
      const step = niceStep(hi - lo, 30), from = Math.ceil(lo / step - 1e-9) * step;
      grid = [lo];
      /* 12 decimals, as the daemon rounds a sweep's range: the same cache keys as a theory sweep */
      for (let b = from; b < hi - 1e-9; b += step)
        if (b > lo + 1e-9) grid.push(Number(b.toFixed(12)));
      grid.push(hi);
    }
    const todo = [];
    for (const alpha of alphas)
      for (const beta of grid) {
        const body = { kind: 'theory', alpha, beta };
        if (isNum(req.kappa)) body.kappa = req.kappa;
        if (isNum(req.theta0)) body.theta0 = req.theta0;
        todo.push(body);
      }
    const points = [];
    const worker = async () => {
      for (let b; (b = todo.shift());) {
        const st = await theoryPoint(b);
        if (st) points.push({ alpha: b.alpha, beta: b.beta, stationary: st });
      }
    };
    const n = todo.length;
    await Promise.all([1, 2, 3, 4, 5, 6].map(worker));
    return points.length ? { points, jobs: n } : null;
  }

  function drawSweep(container, sweep, gs) {
    const sim = sweep.kind !== 'theory';
    const alphas = [...new Set(sweep.points.map(p => p.alpha))].sort((a, b) => a - b);
    const series = [];
    alphas.forEach((a, i) => {
      const color = PALETTE[i % PALETTE.length]; /* one colour per α: its line and its points */
      if (gs) series.push({ name: 'GS α=' + a, pts: gs.points.filter(p => p.alpha === a), line: true, color });
      series.push({ name: (sim ? sweep.kind.toUpperCase() : 'GS') + ' α=' + a,
                    pts: sweep.points.filter(p => p.alpha === a), line: !sim, color });
    });
    const xs = [...new Set(series.flatMap(s => s.pts.map(p => p.beta)))].sort((a, b) => a - b);
    for (const q of STATE_Q) {
      const positive = q === 'theta';
      const rows = xs.map(x => [x, ...series.map(s => {
        const p = s.pts.find(p => p.beta === x);
        const st = p && p.stationary, se = p && p.stationary_se;
        return st ? point(st[q], se ? se[q] : 0, true, positive) : null;
      })]);
      const opts = {};
      for (const s of series)
        opts[s.name] = s.line ? { strokeWidth: 1.5, connectSeparatedPoints: true, drawPoints: !sim,
                                  pointSize: 2, color: s.color }
                              : { plotter: errorBarPlotter, color: s.color };
      const xr = [xs[0], xs[xs.length - 1]], xpad = (xr[1] - xr[0]) * 0.04 || 0.05;
      chart(container, 'sweep-' + q, symbol(q) + ' vs β', ['β', ...series.map(s => s.name)], rows,
            { customBars: true, series: opts, logscale: positive, xlabel: 'β',
              dateWindow: [xr[0] - xpad, xr[1] + xpad], valueRange: extent(rows, positive),
              ylabel: symbol(q) + (positive ? ' (log scale)' : '') });
    }
    if (gs && !document.getElementById('gs-note'))
      container.after(el('p', { id: 'gs-note', class: 'chart-note' },
                         'GS lines: ' + gs.jobs + ' Grad–Sonine theory jobs at the same α, κ and θ₀ ' +
                         '(submitted by this page, cache hits after the first view); points: this ' +
                         'sweep, bars ± one standard error.'));
  }

  async function sweepView() {
    const id = view.dataset.id, container = document.getElementById('sweep-charts');
    let gs = null, first = true;
    const tick = async () => {
      const r = await api('/v1/sweeps/' + id);
      if (!r.ok) return;
      const sweep = r.data;
      if (first && sweep.kind !== 'theory') gs = await theoryLine(sweep);
      first = false;
      drawSweep(container, sweep, gs);
      const bar = document.getElementById('sweep-progress');
      bar.textContent = sweep.state + ' ';
      bar.append(el('progress', { max: 1, value: sweep.progress.toFixed(4) }),
                 ' ' + sweep.done + ' of ' + sweep.points_total + ' done, ' + sweep.failed + ' failed');
      if (sweep.state === 'running') setTimeout(tick, 2000);
      else if (view.dataset.state === 'running') location.reload(); /* the table, now complete */
    };
    await tick();
  }

  /* The job table's page, from GET /v1/jobs with the filters (kind and state by the API, α, β
   * and the label here), newest first as web.c's view_index pages it (?after=ID: the jobs below
   * ID; ?before=ID: those above it), refreshed while any job shown is queued or running. */
  let listTimer = null;
  async function refreshList() {
    clearTimeout(listTimer);
    const f = document.getElementById('filters'), table = document.getElementById('job-table');
    if (!f || !table) return;
    const rows = Number(table.dataset.rows) || 50;
    const get = n => f.elements[n].value.trim();
    const here = new URLSearchParams(location.search);
    const before = Number(here.get('before')) || 0;
    const q = new URLSearchParams();
    for (const n of ['kind', 'status']) if (get(n)) q.set(n, get(n));
    q.set('order', before ? 'oldest' : 'newest');
    const alpha = get('alpha'), beta = get('beta'), label = get('label');
    const status = document.getElementById('list-status');
    const near = (v, s) => s === '' || Math.abs(v - Number(s)) < 1e-9;
    const jobs = [];
    let cursor = before || Number(here.get('after')) || 0, pages = 0;
    for (;;) {
      q.set('limit', '1000');
      q.set('after', cursor);
      const r = await api('/v1/jobs?' + q);
      if (!r.ok) {
        status.textContent = r.data && r.data.error ? r.data.error.message : 'the daemon did not answer';
        status.className = 'err';
        return;
      }
      for (const j of r.data.jobs)
        if (near(j.params.alpha, alpha) && near(j.params.beta, beta) &&
            (label === '' || labelOf(j).includes(label)))
          jobs.push(j);
      if (r.data.next === null || jobs.length > rows || ++pages >= 20) break;
      cursor = r.data.next;
    }
    status.className = '';
    status.textContent = '';
    const shown = jobs.slice(0, rows), beyond = jobs.length > rows;
    if (before) shown.reverse();
    table.tBodies[0].replaceChildren(...shown.map(jobRow));
    pageLinks(shown, before ? beyond : here.has('after'), before ? true : beyond);
    if (shown.some(j => j.state === 'queued' || j.state === 'running'))
      listTimer = setTimeout(refreshList, 2000);
  }

  /* The count and the page links under the table, as view_index draws them. */
  function pageLinks(shown, newer, older) {
    const p = document.getElementById('job-count');
    if (!p) return;
    const link = (id, key, at, text) => {
      const q = new URLSearchParams(location.search);
      q.delete('after');
      q.delete('before');
      q.set(key, at);
      return [' ', el('a', { id, href: '/?' + q }, text)];
    };
    p.replaceChildren(el('span', { id: 'job-count-n' },
                         shown.length + (shown.length === 1 ? ' job' : ' jobs') + ' shown'),
                      ', newest first');
    if (shown.length && newer) p.append(...link('prev-page', 'before', shown[0].id, '← previous (newer)'));
    if (shown.length && older)
      p.append(...link('next-page', 'after', shown[shown.length - 1].id, 'next (older) →'));
    p.append('. JSON: ', el('a', { href: '/v1/jobs?order=newest' }, '/v1/jobs?order=newest'));
  }

  function indexView() {
    const f = document.getElementById('filters');
    /* A new filter starts at the newest page. */
    const apply = ev => {
      if (ev) ev.preventDefault();
      const q = new URLSearchParams();
      for (const n of ['kind', 'status', 'alpha', 'beta', 'label'])
        if (f.elements[n].value.trim()) q.set(n, f.elements[n].value.trim());
      const url = '/' + (q.toString() ? '?' + q : '');
      if (!document.getElementById('job-table')) return location.assign(url); /* a refused filter's page */
      history.replaceState(null, '', url);
      refreshList();
    };
    f.addEventListener('submit', apply);
    f.addEventListener('change', apply);
    if (document.querySelector('#job-table tbody tr[data-state="queued"], #job-table tbody tr[data-state="running"]'))
      listTimer = setTimeout(refreshList, 2000);
    submitForm();
  }

  /* ---- the submit form ---- */

  function submitForm() {
    const form = document.getElementById('submit-form');
    if (!form) return;
    const kind = form.elements.kind;
    const fields = [...form.querySelectorAll('.field')];
    const showKind = () => {
      for (const f of fields) {
        f.hidden = !f.dataset.kinds.split(' ').includes(kind.value);
        const input = f.querySelector('input');
        const def = f.dataset['def' + kind.value.charAt(0).toUpperCase() + kind.value.slice(1)];
        if (input && def !== undefined) input.placeholder = 'default ' + def;
      }
    };
    kind.addEventListener('change', showKind);
    showKind();
    const statusEl = document.getElementById('submit-status');
    /* A sweep's α or β: "0.7, 0.9" is a list, "from:to:step" a range, else one number. */
    const axis = s => {
      if (s.includes(':')) {
        const [from, to, step] = s.split(':').map(x => Number(x.trim()));
        return { from, to, step };
      }
      if (s.includes(',')) return s.split(',').map(x => Number(x.trim()));
      return Number(s);
    };
    const numeric = s => /^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$/.test(s);
    form.addEventListener('submit', async ev => {
      ev.preventDefault();
      for (const e of form.querySelectorAll('.field-error')) e.textContent = '';
      for (const f of fields) f.classList.remove('has-error');
      const sweep = form.elements.what.value === 'sweep';
      const body = {};
      for (const f of fields) {
        if (f.hidden) continue;
        const input = f.querySelector('input, select'), name = f.dataset.field;
        const v = input.value.trim();
        if (v === '') continue;
        if (sweep && (name === 'alpha' || name === 'beta')) body[name] = axis(v);
        else body[name] = (input.tagName === 'SELECT' || !numeric(v)) ? v : Number(v);
      }
      statusEl.textContent = 'submitting…';
      const r = await api(sweep ? '/v1/sweeps' : '/v1/jobs', { method: 'POST', json: body });
      if (r.ok && r.data) {
        const what = sweep ? 'sweep' : 'job';
        statusEl.textContent = '';
        statusEl.append(el('a', { href: '/' + what + 's/' + r.data.id, id: 'submitted' },
                           what + ' ' + r.data.id),
                        sweep ? ' created: ' + r.data.points_total + ' points, ' + r.data.cached + ' cached'
                              : (r.data.cached ? ' (cached: ' + r.data.state + ')' : ' queued'));
        refreshList();
        return;
      }
      statusEl.textContent = '';
      const err = (r.data && r.data.error) || { field: 'body', message: 'the daemon answered ' + r.status };
      /* "beta[3]" or "alpha.step" belong to the field before the bracket or dot */
      const base = (err.field || 'body').replace(/[[.].*$/, '');
      const slot = document.getElementById('err-' + base) || document.getElementById('err-body');
      slot.textContent = err.message;
      const f = fields.find(f => f.dataset.field === base);
      if (f) {
        f.classList.add('has-error');
        f.querySelector('input, select').focus();
      }
    });
  }

  /* With accounts the daemon sends a page without its data to a request without a token (a
   * browser's navigation): ask for the token and load the same page again with it. */
  async function unlock() {
    for (;;) {
      if (!localStorage.getItem(TOKEN_KEY)) await askToken('');
      const r = await api(location.pathname + location.search, { accept: 'text/html' });
      const doc = new DOMParser().parseFromString(r.text, 'text/html');
      const v = doc.getElementById('view');
      if (r.ok && v && v.dataset.restricted !== '1') {
        document.title = doc.title;
        document.getElementById('main').replaceChildren(...doc.getElementById('main').childNodes);
        return;
      }
      localStorage.removeItem(TOKEN_KEY);
      await askToken(r.data && r.data.error ? r.data.error.message : 'this token cannot read the page');
    }
  }

  const views = { index: indexView, job: jobView, sweep: sweepView };
  async function start() {
    if ((document.getElementById('view') || {}).dataset?.restricted === '1') await unlock();
    view = document.getElementById('view');
    Q = JSON.parse((document.getElementById('rg-quantities') || {}).textContent || '[]');
    STATE_Q = Q.map(q => q.name);
    if (view && views[view.dataset.view]) await views[view.dataset.view]();
  }
  start().catch(e => {
    (view || document.getElementById('main')).prepend(el('p', { class: 'err' }, 'page error: ' + e.message));
    throw e;
  });
})();
