// draw.js - the viewer's three canvases: workspace, c-space, strip charts. Plain canvas 2D,
// no library. Every mark drawn here has its line in a legend of index.html.
'use strict';
const L1 = 0.50, L2 = 0.45;   // m
const MODES = ['IDLE', 'TRACKING', 'CONTACT', 'AT_GOAL', 'NO_PATH', 'SAFE_STOP'];
const MODE_COLORS = ['#9e9e9e', '#1f77b4', '#ff7f0e', '#2ca02c', '#505050', '#d62728'];
const VIRIDIS = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];

function viridis(v) {
  v = Math.max(0, Math.min(1, v)) * (VIRIDIS.length - 1);
  const i = Math.min(VIRIDIS.length - 2, Math.floor(v)), f = v - i, a = VIRIDIS[i], b = VIRIDIS[i + 1];
  return [0, 1, 2].map(k => Math.round(a[k] + f * (b[k] - a[k])));
}

function niceTicks(lo, hi, n) {
  const span = hi - lo;
  if (!(span > 0)) return [lo];
  const raw = span / n, mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 2.5, 5, 10].map(s => s * mag).find(s => s >= raw) || raw;
  const out = [];
  for (let t = Math.ceil(lo / step) * step; t <= hi + step * 1e-9; t += step) out.push(+t.toFixed(10));
  return out;
}

// An axes box: data (x, y) to pixels, with ticks and labels.
class Axes {
  constructor(ctx, box, xr, yr) {
    Object.assign(this, { ctx, box, xr, yr });
  }
  X(x) { const b = this.box; return b.x + (x - this.xr[0]) / (this.xr[1] - this.xr[0]) * b.w; }
  Y(y) { const b = this.box; return b.y + b.h - (y - this.yr[0]) / (this.yr[1] - this.yr[0]) * b.h; }
  S(d) { return d / (this.xr[1] - this.xr[0]) * this.box.w; }     // length in x units
  frame(xlabel, ylabel, opt = {}) {
    const c = this.ctx, b = this.box;
    c.save();
    c.strokeStyle = '#444'; c.lineWidth = 1; c.strokeRect(b.x, b.y, b.w, b.h);
    c.fillStyle = '#222'; c.font = '11px sans-serif';
    if (!opt.noX) {
      c.textAlign = 'center'; c.textBaseline = 'top';
      for (const t of niceTicks(this.xr[0], this.xr[1], opt.nx || 6)) {
        const px = this.X(t);
        c.beginPath(); c.moveTo(px, b.y + b.h); c.lineTo(px, b.y + b.h + 4); c.stroke();
        c.fillText(fmt(t), px, b.y + b.h + 5);
        if (opt.grid) { c.save(); c.strokeStyle = 'rgba(0,0,0,0.08)'; c.beginPath(); c.moveTo(px, b.y); c.lineTo(px, b.y + b.h); c.stroke(); c.restore(); }
      }
      if (xlabel) c.fillText(xlabel, b.x + b.w / 2, b.y + b.h + 19);
    }
    c.textAlign = 'right'; c.textBaseline = 'middle';
    for (const t of niceTicks(this.yr[0], this.yr[1], opt.ny || 6)) {
      const py = this.Y(t);
      c.beginPath(); c.moveTo(b.x - 4, py); c.lineTo(b.x, py); c.stroke();
      c.fillText(fmt(t), b.x - 6, py);
      if (opt.grid) { c.save(); c.strokeStyle = 'rgba(0,0,0,0.08)'; c.beginPath(); c.moveTo(b.x, py); c.lineTo(b.x + b.w, py); c.stroke(); c.restore(); }
    }
    if (ylabel) {
      c.save(); c.translate(b.x - (opt.ylabelOff || 38), b.y + b.h / 2); c.rotate(-Math.PI / 2);
      c.textAlign = 'center'; c.textBaseline = 'middle'; c.fillText(ylabel, 0, 0); c.restore();
    }
    c.restore();
  }
  clip() { const c = this.ctx, b = this.box; c.save(); c.beginPath(); c.rect(b.x, b.y, b.w, b.h); c.clip(); }
}

function fmt(v) {
  const a = Math.abs(v);
  if (a === 0) return '0';
  if (a >= 1000) return v.toFixed(0);
  if (a >= 10) return (+v.toFixed(1)).toString();
  return (+v.toFixed(2)).toString();
}

function fk(t1, t3) {
  const e = [L1 * Math.cos(t1), L1 * Math.sin(t1)];
  return [e, [e[0] + L2 * Math.cos(t1 + t3), e[1] + L2 * Math.sin(t1 + t3)]];
}

let hatchCache = {};
function hatch(ctx, color) {
  if (!hatchCache[color]) {
    const p = document.createElement('canvas'); p.width = p.height = 8;
    const c = p.getContext('2d'); c.strokeStyle = color; c.lineWidth = 1.2;
    c.beginPath(); c.moveTo(0, 8); c.lineTo(8, 0); c.moveTo(-2, 2); c.lineTo(2, -2); c.moveTo(6, 10); c.lineTo(10, 6); c.stroke();
    hatchCache[color] = ctx.createPattern(p, 'repeat');
  }
  return hatchCache[color];
}

function polyline(ax, pts, color, width, dash) {
  const c = ax.ctx;
  c.save(); c.strokeStyle = color; c.lineWidth = width; if (dash) c.setLineDash(dash);
  c.beginPath();
  let pen = false;
  for (const p of pts) {
    if (p === null) { pen = false; continue; }
    if (!pen) { c.moveTo(ax.X(p[0]), ax.Y(p[1])); pen = true; } else c.lineTo(ax.X(p[0]), ax.Y(p[1]));
  }
  c.stroke(); c.restore();
}

function arrow(c, x0, y0, x1, y1, color, width) {
  const len = Math.hypot(x1 - x0, y1 - y0);
  if (len < 2) return;
  const a = Math.atan2(y1 - y0, x1 - x0), h = Math.min(10, len / 2);
  c.save(); c.strokeStyle = c.fillStyle = color; c.lineWidth = width;
  c.beginPath(); c.moveTo(x0, y0); c.lineTo(x1, y1); c.stroke();
  c.beginPath(); c.moveTo(x1, y1);
  c.lineTo(x1 - h * Math.cos(a - 0.4), y1 - h * Math.sin(a - 0.4));
  c.lineTo(x1 - h * Math.cos(a + 0.4), y1 - h * Math.sin(a + 0.4)); c.closePath(); c.fill();
  c.restore();
}

// ---- workspace ------------------------------------------------------------------------
function drawWorkspace(cv, S) {
  const c = cv.getContext('2d'), g = S.geometry || {};
  c.clearRect(0, 0, cv.width, cv.height);
  const ax = new Axes(c, { x: 56, y: 12, w: cv.width - 70, h: cv.height - 56 }, [-1, 1], [-1, 1]);
  ax.clip();
  c.save(); c.strokeStyle = '#888'; c.setLineDash([2, 3]);
  c.beginPath(); c.arc(ax.X(0), ax.Y(0), ax.S(L1 + L2), 0, 2 * Math.PI); c.stroke(); c.restore();
  for (const b of g.known || []) {
    c.fillStyle = '#b0b0b0'; c.fillRect(ax.X(b[0]), ax.Y(b[3]), ax.S(b[2] - b[0]), ax.S(b[3] - b[1]));
  }
  for (const b of g.hidden || []) {
    const r = [ax.X(b[0]), ax.Y(b[3]), ax.S(b[2] - b[0]), ax.S(b[3] - b[1])];
    c.fillStyle = '#f4b6b6'; c.fillRect(...r);
    c.fillStyle = hatch(c, '#d62728'); c.fillRect(...r);
    c.strokeStyle = '#d62728'; c.lineWidth = 1.5; c.strokeRect(...r);
  }
  if (g.wall_x !== null && g.wall_x !== undefined) {
    const x = ax.X(g.wall_x);
    c.fillStyle = '#dcdcdc'; c.fillRect(x, ax.box.y, ax.box.x + ax.box.w - x, ax.box.h);
    c.fillStyle = hatch(c, '#555'); c.fillRect(x, ax.box.y, ax.box.x + ax.box.w - x, ax.box.h);
    c.strokeStyle = '#333'; c.lineWidth = 2; c.beginPath(); c.moveTo(x, ax.box.y); c.lineTo(x, ax.box.y + ax.box.h); c.stroke();
  }
  for (const gw of g.goal_ws || []) {
    c.fillStyle = '#000'; c.beginPath(); c.arc(ax.X(gw[0]), ax.Y(gw[1]), ax.S(g.goal_radius || 0.05), 0, 2 * Math.PI); c.fill();
  }
  for (const gj of g.goal || []) {
    const [e, p] = fk(gj[0], gj[1]);
    polyline(ax, [[0, 0], e, p], 'rgba(0,0,0,0.3)', 1);
    c.fillStyle = '#000'; c.font = '18px sans-serif'; c.textAlign = 'center'; c.textBaseline = 'middle';
    c.fillText('\u2605', ax.X(p[0]), ax.Y(p[1]));
  }
  // end-point trail, by mode (CONTACT: equipotential following)
  const tr = S.trail;
  for (let i = 1; i < tr.length; i++) {
    const a = tr[i - 1], b = tr[i];
    c.strokeStyle = b[5] === 2 ? '#ff7f0e' : '#1f77b4'; c.lineWidth = b[5] === 2 ? 2.2 : 1.4;
    c.beginPath(); c.moveTo(ax.X(a[1]), ax.Y(a[2])); c.lineTo(ax.X(b[1]), ax.Y(b[2])); c.stroke();
  }
  let drawn = 0;
  const st = S.frame && S.frame.state;
  if (st && st.theta && st.theta[0] !== null && st.theta[1] !== null) {
    const [e, p] = fk(st.theta[0], st.theta[1]);
    const lr = g.link_radius || [0.03, 0.03];
    c.save(); c.lineCap = 'round'; c.strokeStyle = 'rgba(68,68,68,0.9)';
    c.lineWidth = Math.max(3, ax.S(2 * lr[0])); c.beginPath(); c.moveTo(ax.X(0), ax.Y(0)); c.lineTo(ax.X(e[0]), ax.Y(e[1])); c.stroke();
    c.lineWidth = Math.max(3, ax.S(2 * lr[1])); c.beginPath(); c.moveTo(ax.X(e[0]), ax.Y(e[1])); c.lineTo(ax.X(p[0]), ax.Y(p[1])); c.stroke();
    c.restore();
    c.fillStyle = '#fff'; c.strokeStyle = '#000';
    for (const q of [[0, 0], e]) { c.beginPath(); c.arc(ax.X(q[0]), ax.Y(q[1]), 4, 0, 2 * Math.PI); c.fill(); c.stroke(); }
    c.fillStyle = '#8c564b'; c.beginPath(); c.arc(ax.X(p[0]), ax.Y(p[1]), Math.max(4, ax.S(0.02)), 0, 2 * Math.PI); c.fill();
    drawn = 1;
    const w = S.frame.wrist;
    if (w && w.pose) {   // platform displacement from nominal, magnified x10
      const dx = 10 * (w.pose[0] || 0), dy = 10 * (w.pose[1] || 0), rz = 10 * (w.pose[5] || 0);
      c.save(); c.translate(ax.X(p[0] + dx), ax.Y(p[1] + dy)); c.rotate(-(st.theta[0] + st.theta[1] + rz));
      c.strokeStyle = '#9467bd'; c.lineWidth = 2; const s = ax.S(0.06); c.strokeRect(-s / 2, -s / 2, s, s); c.restore();
    }
    const f = st.wrench;
    if (f && f[0] !== null && f[1] !== null)
      arrow(c, ax.X(p[0]), ax.Y(p[1]), ax.X(p[0] + 0.002 * f[0]), ax.Y(p[1] + 0.002 * f[1]), '#d62728', 2.5);
    const te = st.tau_ext;
    if (te) [[0, 0], e].forEach((q, i) => {           // an arc at each joint, 1 rad per 20 N m
      const ang = Math.max(-3, Math.min(3, (te[i] || 0) / 20));
      if (Math.abs(ang) < 0.05) return;
      const base = i === 0 ? st.theta[0] : st.theta[0] + st.theta[1], r = 22 + 6 * i;
      c.save(); c.strokeStyle = c.fillStyle = '#e377c2'; c.lineWidth = 2;
      c.beginPath(); c.arc(ax.X(q[0]), ax.Y(q[1]), r, -base, -(base + ang), ang > 0); c.stroke();
      const ea = base + ang, ex = ax.X(q[0]) + r * Math.cos(ea), ey = ax.Y(q[1]) - r * Math.sin(ea);
      const tx = -Math.sin(ea) * Math.sign(ang), ty = -Math.cos(ea) * Math.sign(ang);
      c.beginPath(); c.moveTo(ex + 6 * tx, ey + 6 * ty); c.lineTo(ex - 4 * ty, ey + 4 * tx); c.lineTo(ex + 4 * ty, ey - 4 * tx); c.fill();
      c.restore();
    });
  }
  c.fillStyle = '#000'; c.fillRect(ax.X(0) - 5, ax.Y(0) - 5, 10, 10);
  c.restore();
  ax.frame('x [m]', 'y [m]', { grid: true });
  if (!S.geometry || !S.geometry.scenario) {
    c.fillStyle = '#8b0000'; c.font = '11px sans-serif'; c.textAlign = 'left'; c.textBaseline = 'top';
    c.fillText('run folder not found: obstacles, goal and wall unknown (the arm is drawn)', ax.box.x + 4, ax.box.y + 4);
  }
  return drawn;
}

// ---- c-space --------------------------------------------------------------------------
let fieldImg = null, fieldImgSeq = -1, fieldContours = [];
let fieldRanks = [];   // sorted phi of the free cells: the colour is a cell's rank among them
function phiColor(v) {
  const a = fieldRanks;
  if (a.length < 2) return viridis(v);
  let lo = 0, hi = a.length - 1;
  while (lo < hi) { const m = (lo + hi) >> 1; if (a[m] < v) lo = m + 1; else hi = m; }
  return viridis(lo / (a.length - 1));
}
function fieldImage(f) {
  fieldRanks = [];
  for (let i = 0; i < f.rows * f.cols; i++) if (f.cell.charCodeAt(i) === 48) fieldRanks.push(f.phi[i]);
  fieldRanks.sort((a, b) => a - b);
  const img = document.createElement('canvas'); img.width = f.cols; img.height = f.rows;
  const c = img.getContext('2d'), d = c.createImageData(f.cols, f.rows);
  for (let r = 0; r < f.rows; r++) for (let k = 0; k < f.cols; k++) {
    const i = r * f.cols + k, o = ((f.rows - 1 - r) * f.cols + k) * 4, cell = f.cell.charCodeAt(i) - 48;
    const rgb = cell === 1 ? [176, 176, 176] : cell === 2 ? [0, 0, 0] : cell === 3 ? [214, 39, 40]
      : cell === 4 ? [80, 80, 80] : phiColor(f.phi[i]);
    d.data[o] = rgb[0]; d.data[o + 1] = rgb[1]; d.data[o + 2] = rgb[2]; d.data[o + 3] = 255;
  }
  c.putImageData(d, 0, 0);
  return img;
}

// marching squares on phi over free and goal cells; segments in cell-centre coordinates
function contours(f) {
  const free = [], segs = [];
  for (let i = 0; i < f.rows * f.cols; i++) { const c = f.cell.charCodeAt(i) - 48; if (c === 0) free.push(f.phi[i]); }
  if (free.length < 5) return segs;
  free.sort((a, b) => a - b);
  const levels = [...new Set([0.08, 0.2, 0.32, 0.44, 0.56, 0.68, 0.8, 0.92].map(q => free[Math.floor(q * (free.length - 1))]))];
  const ok = i => { const c = f.cell.charCodeAt(i) - 48; return c === 0 || c === 2; };
  for (const lv of levels) for (let r = 0; r + 1 < f.rows; r++) for (let k = 0; k + 1 < f.cols; k++) {
    const ids = [r * f.cols + k, r * f.cols + k + 1, (r + 1) * f.cols + k + 1, (r + 1) * f.cols + k];
    if (!ids.every(ok)) continue;
    const v = ids.map(i => f.phi[i]), P = [[k, r], [k + 1, r], [k + 1, r + 1], [k, r + 1]], pts = [];
    for (let e = 0; e < 4; e++) {
      const a = v[e], b = v[(e + 1) % 4];
      if ((a < lv) !== (b < lv)) {
        const t = (lv - a) / (b - a), pa = P[e], pb = P[(e + 1) % 4];
        pts.push([pa[0] + t * (pb[0] - pa[0]), pa[1] + t * (pb[1] - pa[1])]);
      }
    }
    if (pts.length >= 2) segs.push([pts[0], pts[1]]);
    if (pts.length === 4) segs.push([pts[2], pts[3]]);
  }
  return segs;
}

function phiAt(f, x, y) {    // bilinear in cell-centre coordinates (x: column, y: row)
  const k = Math.max(0, Math.min(f.cols - 1.001, x)), r = Math.max(0, Math.min(f.rows - 1.001, y));
  const k0 = Math.floor(k), r0 = Math.floor(r), a = k - k0, b = r - r0, P = (rr, kk) => f.phi[rr * f.cols + kk];
  return (1 - a) * (1 - b) * P(r0, k0) + a * (1 - b) * P(r0, k0 + 1) + (1 - a) * b * P(r0 + 1, k0) + a * b * P(r0 + 1, k0 + 1);
}

function streamline(f, th) {  // from the arm along -grad phi, 0.4-cell steps, at most 600
  const dx = (f.hi[0] - f.lo[0]) / f.cols, dy = (f.hi[1] - f.lo[1]) / f.rows;
  let x = (th[0] - f.lo[0]) / dx - 0.5, y = (th[1] - f.lo[1]) / dy - 0.5;
  const pts = [];
  for (let n = 0; n < 600; n++) {
    const kc = Math.round(x), rc = Math.round(y);
    if (kc < 0 || rc < 0 || kc >= f.cols || rc >= f.rows) break;
    const cell = f.cell.charCodeAt(rc * f.cols + kc) - 48;
    pts.push([f.lo[0] + (x + 0.5) * dx, f.lo[1] + (y + 0.5) * dy]);
    if (cell === 2 || (n > 2 && cell !== 0)) break;
    const gx = phiAt(f, x + 0.5, y) - phiAt(f, x - 0.5, y), gy = phiAt(f, x, y + 0.5) - phiAt(f, x, y - 0.5);
    const g = Math.hypot(gx, gy);
    if (!(g > 1e-12)) break;
    x -= 0.4 * gx / g; y -= 0.4 * gy / g;
  }
  return pts;
}

function breakWraps(pts) {
  const out = [];
  for (let i = 0; i < pts.length; i++) {
    if (i && Math.abs(pts[i][0] - pts[i - 1][0]) > Math.PI) out.push(null);
    out.push(pts[i]);
  }
  return out;
}

function drawCspace(cv, S) {
  const c = cv.getContext('2d'), f = S.field;
  c.clearRect(0, 0, cv.width, cv.height);
  const lo = f ? f.lo : [-Math.PI, -Math.PI], hi = f ? f.hi : [Math.PI, Math.PI];
  const ax = new Axes(c, { x: 56, y: 12, w: cv.width - 122, h: cv.height - 56 }, [lo[0], hi[0]], [lo[1], hi[1]]);
  let drawn = 0;
  ax.clip();
  if (f) {
    if (fieldImgSeq !== S.fieldsReceived) {
      fieldImg = fieldImage(f); fieldContours = contours(f); fieldImgSeq = S.fieldsReceived;
    }
    c.imageSmoothingEnabled = false;
    c.drawImage(fieldImg, ax.box.x, ax.box.y, ax.box.w, ax.box.h);
    const dx = (hi[0] - lo[0]) / f.cols, dy = (hi[1] - lo[1]) / f.rows;
    const cx = k => lo[0] + (k + 0.5) * dx, cy = r => lo[1] + (r + 0.5) * dy;
    c.save(); c.strokeStyle = 'rgba(255,255,255,0.75)'; c.lineWidth = 0.8; c.beginPath();
    for (const [a, b] of fieldContours) { c.moveTo(ax.X(cx(a[0])), ax.Y(cy(a[1]))); c.lineTo(ax.X(cx(b[0])), ax.Y(cy(b[1]))); }
    c.stroke(); c.restore();
    c.save(); c.strokeStyle = '#d62728'; c.lineWidth = 1.5;
    for (const i of f.learned) {
      const r = Math.floor(i / f.cols), k = i % f.cols;
      c.beginPath(); c.arc(ax.X(cx(k)), ax.Y(cy(r)), Math.max(4, 0.9 * ax.S(dx)), 0, 2 * Math.PI); c.stroke();
    }
    c.restore();
    drawn = 1;
  } else {
    c.fillStyle = '#f0f0f0'; c.fillRect(ax.box.x, ax.box.y, ax.box.w, ax.box.h);
    c.fillStyle = '#666'; c.font = '13px sans-serif'; c.textAlign = 'center';
    c.fillText('no HARMONIC_FIELD received (not a field run, or none yet)', ax.box.x + ax.box.w / 2, ax.box.y + ax.box.h / 2);
  }
  const th = S.trail.map(p => [p[3], p[4]]);
  if (th.length > 1) polyline(ax, breakWraps(th), '#ff7f0e', 2.5);
  if (f && f.start) { c.fillStyle = '#ff7f0e'; c.strokeStyle = '#000'; c.beginPath(); c.arc(ax.X(f.start[0]), ax.Y(f.start[1]), 6, 0, 2 * Math.PI); c.fill(); c.stroke(); }
  const st = S.frame && S.frame.state;
  if (st && st.theta && st.theta[0] !== null) {
    if (f) polyline(ax, breakWraps(streamline(f, st.theta)), '#00e5ff', 2, [6, 4]);
    c.fillStyle = 'yellow'; c.strokeStyle = '#000'; c.lineWidth = 1.5;
    c.fillRect(ax.X(st.theta[0]) - 6, ax.Y(st.theta[1]) - 6, 12, 12); c.strokeRect(ax.X(st.theta[0]) - 6, ax.Y(st.theta[1]) - 6, 12, 12);
  }
  c.restore();
  ax.frame('\u03b8\u2081 [rad]', '\u03b8\u2083 [rad]', {});
  // colour bar of phi
  const bx = ax.box.x + ax.box.w + 14, by = ax.box.y, bh = ax.box.h;
  for (let i = 0; i < bh; i++) { const rgb = viridis(1 - i / bh); c.fillStyle = `rgb(${rgb})`; c.fillRect(bx, by + i, 12, 1); }
  c.strokeStyle = '#444'; c.strokeRect(bx, by, 12, bh);
  c.fillStyle = '#222'; c.font = '10px sans-serif'; c.textAlign = 'left'; c.textBaseline = 'middle';
  if (f && fieldRanks.length > 1) for (const q of [0, 0.25, 0.5, 0.75, 1]) {   // phi at these ranks
    const v = fieldRanks[Math.round(q * (fieldRanks.length - 1))];
    c.fillText(v < 0.995 ? v.toFixed(v < 0.1 ? 3 : 2) : v.toFixed(3), bx + 15, by + bh * (1 - q));
  }
  c.save(); c.translate(bx + 6, by + bh + 20); c.textAlign = 'center'; c.fillText('\u03c6 [1]', 0, 0); c.restore();
  return drawn;
}

// ---- strip charts -----------------------------------------------------------------------
function drawStrips(cv, S) {
  const c = cv.getContext('2d'), d = S.strip;
  c.clearRect(0, 0, cv.width, cv.height);
  const t0 = d.length ? d[0][0] : 0, t1 = d.length ? Math.max(d[d.length - 1][0], t0 + 1) : 1;
  const x0 = 70, w = cv.width - 90, hs = [92, 40, 92, 92, 40], gap = 14;
  let y = 8;
  const boxes = hs.map(h => { const b = { x: x0, y, w, h }; y += h + gap; return b; });
  const col = (i) => d.map(r => r[i]);
  const rng = (vals, lo0, hi0) => {
    let lo = lo0, hi = hi0;
    for (const v of vals) if (v !== null && v !== undefined && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    return [lo, hi > lo ? hi * 1.05 : lo + 1];
  };
  const series = (ax, i, color, dash) => polyline(ax, d.map(r => (r[i] === null || r[i] === undefined) ? null : [r[0], r[i]]), color, 1.3, dash);
  // 1: force
  let ax = new Axes(c, boxes[0], [t0, t1], rng([...col(1), ...col(2), ...col(6)], 0, 1));
  ax.clip(); series(ax, 6, '#7f7f7f', [4, 3]); series(ax, 1, '#d62728'); series(ax, 2, '#9467bd'); c.restore();
  ax.frame('', 'force [N]', { noX: true, ny: 4, grid: true });
  // 2: mode bands
  ax = new Axes(c, boxes[1], [t0, t1], [0, 1]);
  ax.clip();
  for (let i = 0; i < d.length;) {
    let j = i; while (j + 1 < d.length && d[j + 1][3] === d[i][3]) j++;
    const m = d[i][3], xa = ax.X(d[i][0]), xb = ax.X(j + 1 < d.length ? d[j + 1][0] : d[j][0] + 0.01);
    c.fillStyle = MODE_COLORS[m] || '#eee'; c.fillRect(xa, ax.box.y, Math.max(1, xb - xa), ax.box.h);
    if (xb - xa > 50 && MODES[m]) { c.fillStyle = '#fff'; c.font = 'bold 11px sans-serif'; c.textAlign = 'center'; c.textBaseline = 'middle'; c.fillText(MODES[m], (xa + xb) / 2, ax.box.y + ax.box.h / 2); }
    i = j + 1;
  }
  c.restore();
  c.strokeStyle = '#444'; c.strokeRect(ax.box.x, ax.box.y, ax.box.w, ax.box.h);
  c.fillStyle = '#222'; c.font = '11px sans-serif'; c.textAlign = 'right'; c.textBaseline = 'middle'; c.fillText('mode', x0 - 8, ax.box.y + ax.box.h / 2);
  // 3: tick time
  const per = S.frame && S.frame.ctrl ? S.frame.ctrl.tick_period_us : null;
  ax = new Axes(c, boxes[2], [t0, t1], rng(col(4), 0, per ? per * 1.1 : 10));
  ax.clip(); series(ax, 4, '#2ca02c');
  if (per) polyline(ax, [[t0, per], [t1, per]], '#d62728', 1, [5, 4]);
  c.restore();
  ax.frame('', 'tick time [\u00b5s]', { noX: true, ny: 4, grid: true });
  // 4: phi
  ax = new Axes(c, boxes[3], [t0, t1], rng(col(5), 0, 0.1));
  ax.clip(); series(ax, 5, '#17becf'); c.restore();
  ax.frame('', '\u03c6 at the arm [1]', { noX: true, ny: 4, grid: true });
  if (!col(5).some(v => v !== null)) note(c, ax.box, 'no \u03c6: not a field run');
  // 5: instructions per tick (PIL)
  ax = new Axes(c, boxes[4], [t0, t1], [0, 1]);
  ax.frame('simulated time t [s]', 'instr./tick', { ny: 1, nx: 10, ylabelOff: 30 });
  const ipt = S.frame && S.frame.instructions_per_tick;
  note(c, ax.box, ipt ? `instructions per tick: ${ipt}` : 'instructions per tick: not published by this run (PIL runs only)');
}

function note(c, b, text) {
  c.save(); c.fillStyle = '#777'; c.font = '11px sans-serif'; c.textAlign = 'left'; c.textBaseline = 'middle';
  c.fillText(text, b.x + 8, b.y + b.h / 2); c.restore();
}
