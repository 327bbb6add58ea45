// mkmquad report viewer: skeleton playback, footfall strip with a cursor, the current stride's
// numbers; plain canvas, no library, no network. Data: the JSON in #mkm-data (viewer.py).
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("mkm-data").textContent);
  D.strides = D.stride_rows.map((r) => Object.fromEntries(D.stride_keys.map((k, i) => [k, r[i]])));
  const COL = { LF: "#1f77b4", RF: "#d62728", LH: "#2ca02c", RH: "#ff7f0e" };
  const ROWS = ["LH", "LF", "RF", "RH"];
  const GAIT = { walk: "#4c72b0", amble: "#64b5cd", pace: "#dd8452", trot: "#55a868",
    canter: "#c44e52", transverse_gallop: "#8172b3", rotary_gallop: "#937860",
    half_bound: "#da8bc3", bound: "#8c8c8c", pronk: "#ccb974" };
  const b64 = (s) => { const t = atob(s), u = new Uint8Array(t.length);
    for (let i = 0; i < t.length; i++) u[i] = t.charCodeAt(i); return u; };
  const rawPos = new DataView(b64(D.positions).buffer);
  const states = b64(D.states);
  const P = D.n_points, F = D.n_display;
  const legOf = new Int8Array(P).fill(-1);
  D.limbs.forEach((k, j) => D.chains[k].forEach((p) => { legOf[p] = j; }));
  const C = D.coords;  // 3, or 2 for a 2-D track (no side coordinate stored: it is 0)
  function point(fd, p) {
    const o = ((fd * P + p) * C) * 2;
    const qx = rawPos.getInt16(o, true);
    if (qx === -32768) return null;
    const v = [D.lo[0] + (qx + 32767) * D.scale[0],
      D.lo[1] + (rawPos.getInt16(o + 2, true) + 32767) * D.scale[1], 0];
    if (C === 3) v[2] = D.lo[2] + (rawPos.getInt16(o + 4, true) + 32767) * D.scale[2];
    return v;
  }
  // Body size for the zoom: the median spread of a frame's points over a few frames.
  function spread(fd) { let lo = Infinity, hi = -Infinity;
    for (let p = 0; p < P; p++) { const v = point(fd, p); if (!v) continue;
      lo = Math.min(lo, v[0]); hi = Math.max(hi, v[0]); } return hi - lo; }
  const sizes = []; for (let i = 0; i < 15; i++) { const s = spread(Math.floor(i * (F - 1) / 14));
    if (isFinite(s) && s > 0) sizes.push(s); }
  sizes.sort((a, b) => a - b);
  const body = sizes.length ? sizes[sizes.length >> 1] : 1;

  const skel = document.getElementById("mkm-skel"), strip = document.getElementById("mkm-strip");
  const scrub = document.getElementById("mkm-scrub"), info = document.getElementById("mkm-info");
  const playBtn = document.getElementById("mkm-play"), speedSel = document.getElementById("mkm-speed");
  const loopSel = document.getElementById("mkm-loop");
  const V = { frame: 0, playing: false, speed: 1, loop: null, yaw: 0.35, pitch: 0.25, drawn: 0,
    cursorX: 0 };

  // A 2-D track over its video: the kept frame nearest the current time under the keypoints,
  // the display coordinates mapped back to the video's pixels (to_image), then letterboxed.
  const VID = D.video, imgs = VID ? VID.frames.map(() => null) : [];
  function videoImage(i) {
    if (!imgs[i]) { const im = new Image();
      im.onload = () => { if (V.want === i) drawSkeleton(); };
      im.src = "data:image/jpeg;base64," + VID.frames[i]; imgs[i] = im; }
    return imgs[i];
  }
  function nearestFrame(t) { let lo = 0, hi = VID.t.length - 1;
    while (lo < hi) { const mid = (lo + hi) >> 1; if (VID.t[mid] < t) lo = mid + 1; else hi = mid; }
    return lo > 0 && t - VID.t[lo - 1] < VID.t[lo] - t ? lo - 1 : lo; }
  function videoProjection(g, W, H) {
    const i = nearestFrame(V.frame / D.fps), im = videoImage(i); V.want = i;
    const s = Math.min(W / VID.width, H / VID.height);
    const ox = (W - VID.width * s) / 2, oy = (H - VID.height * s) / 2, M = VID.to_image;
    g.fillStyle = "#000"; g.fillRect(0, 0, W, H);
    if (im.complete && im.naturalWidth) {
      g.drawImage(im, ox, oy, VID.width * s, VID.height * s); skel.dataset.video = String(i);
    } else skel.dataset.video = "";
    return (x, y) => [ox + (M[0][0] * x + M[0][1] * y) * s, oy + (M[1][0] * x + M[1][1] * y) * s];
  }

  function drawSkeleton() {
    const g = skel.getContext("2d"), W = skel.width, H = skel.height;
    g.clearRect(0, 0, W, H); g.fillStyle = "#fafafa"; g.fillRect(0, 0, W, H);
    const fd = Math.min(F - 1, Math.round(V.frame / D.step));
    const pts = []; let cx = 0, cz = 0, n = 0;
    for (let p = 0; p < P; p++) { const v = point(fd, p); pts.push(v);
      if (v) { cx += v[0]; cz += v[2]; n++; } }
    if (n) { cx /= n; cz /= n; }
    const s = 0.55 * W / body, cy = Math.cos(V.yaw), sy = Math.sin(V.yaw);
    const cp = Math.cos(V.pitch), sp = Math.sin(V.pitch);
    const proj = VID ? videoProjection(g, W, H) : (x, y, z) => { x -= cx; z -= cz; y -= D.ground;
      const xr = x * cy + z * sy, zr = -x * sy + z * cy;
      return [W / 2 + xr * s, H * 0.78 - (y * cp - zr * sp) * s]; };
    g.strokeStyle = "#ddd"; g.lineWidth = 1;  // the ground grid, one body size a side
    const stepG = body / 4;
    for (let i = -6; i <= 6 && !VID; i++) {
      const gx = Math.round(cx / stepG) * stepG + i * stepG;
      let a = proj(gx, D.ground, cz - 1.5 * body), b = proj(gx, D.ground, cz + 1.5 * body);
      g.beginPath(); g.moveTo(a[0], a[1]); g.lineTo(b[0], b[1]); g.stroke();
      a = proj(cx - 1.5 * body, D.ground, cz + i * stepG / 2);
      b = proj(cx + 1.5 * body, D.ground, cz + i * stepG / 2);
      if (Math.abs(i) <= 6) { g.beginPath(); g.moveTo(a[0], a[1]); g.lineTo(b[0], b[1]); g.stroke(); }
    }
    let drawn = 0;
    g.lineCap = "round";
    for (const [a, b] of D.bones) {
      const pa = pts[a], pb = pts[b]; if (!pa || !pb) continue;
      const j = legOf[a] >= 0 && legOf[a] === legOf[b] ? legOf[b] : -1;
      g.strokeStyle = j >= 0 ? COL[D.limbs[j]] : "#555"; g.lineWidth = j >= 0 ? 3 : 2.5;
      const A = proj(pa[0], pa[1], pa[2]), B = proj(pb[0], pb[1], pb[2]);
      g.beginPath(); g.moveTo(A[0], A[1]); g.lineTo(B[0], B[1]); g.stroke(); drawn++;
    }
    const mask = states[Math.min(D.frames - 1, Math.floor(V.frame))];
    D.limbs.forEach((k, j) => { const v = pts[D.feet[j]]; if (!v) return;
      const A = proj(v[0], v[1], v[2]); g.beginPath(); g.arc(A[0], A[1], 6, 0, 2 * Math.PI);
      g.lineWidth = 2; g.strokeStyle = COL[k];
      if (mask & (1 << j)) { g.fillStyle = COL[k]; g.fill(); } else { g.fillStyle = "#fff"; g.fill(); }
      g.stroke(); g.fillStyle = COL[k]; g.font = "11px sans-serif"; g.fillText(k, A[0] + 8, A[1] - 6);
      drawn++; });
    const label = `t = ${(V.frame / D.fps).toFixed(2)} s   frame ${Math.floor(V.frame)}` +
      `   filled foot: in support` + (VID ? `   video frame at ${VID.t[V.want].toFixed(2)} s`
        : "   drag to turn");
    g.font = "12px sans-serif";
    if (VID) { g.fillStyle = "rgba(255,255,255,0.85)"; g.fillRect(4, 3, g.measureText(label).width + 8, 18); }
    g.fillStyle = "#222"; g.fillText(label, 8, 16);
    V.drawn = drawn; skel.dataset.drawn = String(drawn);
  }

  function drawStrip() {
    const g = strip.getContext("2d"), W = strip.width, H = strip.height, L = 28;
    const top = 14, rh = (H - top - 4) / 4, x = (f) => L + (W - L - 4) * f / D.frames;
    g.clearRect(0, 0, W, H); g.fillStyle = "#fff"; g.fillRect(0, 0, W, H);
    for (const t of D.transitions) { g.fillStyle = "rgba(255,204,0,0.35)";
      g.fillRect(x(t.start), 0, x(t.end) - x(t.start), H); }
    for (const b of D.bouts) { g.fillStyle = GAIT[b.gait] || "#999";
      g.fillRect(x(b.start), 1, x(b.end) - x(b.start), top - 4);
      g.fillStyle = "#fff"; g.font = "9px sans-serif"; g.fillText(b.gait.replace("_", " "), x(b.start) + 3, top - 5); }
    ROWS.forEach((k, r) => { const y = top + r * rh; g.fillStyle = "#222"; g.font = "10px sans-serif";
      g.fillText(k, 4, y + rh * 0.7); g.fillStyle = COL[k];
      for (const [a, b] of D.stance[k]) g.fillRect(x(a), y + 2, Math.max(1, x(b) - x(a)), rh - 4); });
    V.cursorX = x(V.frame);
    g.strokeStyle = "#000"; g.lineWidth = 2; g.beginPath(); g.moveTo(V.cursorX, 0);
    g.lineTo(V.cursorX, H); g.stroke();
    strip.dataset.cursorX = V.cursorX.toFixed(1);
  }

  const fmt = (v, unit) => v === null || v === undefined ? "–" : typeof v === "number" ?
    (unit === "%" ? v.toFixed(0) : Math.abs(v) >= 100 ? v.toFixed(0) : v.toPrecision(3)) : String(v);
  let shownStride = -2;
  function drawInfo() {
    const f = V.frame;
    const i = D.strides.findIndex((r) => r.start_frame <= f && f < r.end_frame);
    if (i === shownStride) return;
    shownStride = i;
    document.querySelectorAll("tr.current").forEach((tr) => tr.classList.remove("current"));
    info.textContent = "";
    const h = document.createElement("b");
    if (i < 0) { h.textContent = "no stride here"; info.appendChild(h); return; }
    const row = D.strides[i];
    h.textContent = `stride ${i}`; info.appendChild(h);
    const tab = document.createElement("table");
    for (const c of D.columns) { const tr = document.createElement("tr");
      const a = document.createElement("td"), b = document.createElement("td");
      a.textContent = c.header; b.textContent = fmt(row[c.key], c.unit); a.style.textAlign = "left";
      tr.append(a, b); tab.appendChild(tr); }
    info.appendChild(tab);
    const tr = document.querySelector(`tr[data-stride='${i}']`); if (tr) tr.classList.add("current");
  }

  function draw() { drawSkeleton(); drawStrip(); drawInfo(); scrub.value = String(Math.floor(V.frame)); }
  function seek(f) { V.frame = Math.max(0, Math.min(D.frames - 1, f)); draw(); }
  function setLoop(range) { V.loop = range; if (range && (V.frame < range[0] || V.frame >= range[1])) V.frame = range[0]; }
  let last = null;
  function tick(t) {
    if (!V.playing) { last = null; return; }
    if (last !== null) {
      let f = V.frame + (t - last) / 1000 * D.fps * V.speed;
      const [a, b] = V.loop || [0, D.frames - 1];
      if (f >= b) f = a + ((f - a) % Math.max(1, b - a));
      V.frame = f; draw();
    }
    last = t; requestAnimationFrame(tick);
  }
  function play(on) { V.playing = on; playBtn.textContent = on ? "pause" : "play"; if (on) requestAnimationFrame(tick); }
  playBtn.addEventListener("click", () => play(!V.playing));
  scrub.addEventListener("input", () => seek(Number(scrub.value)));
  speedSel.addEventListener("change", () => { V.speed = Number(speedSel.value); });
  loopSel.addEventListener("change", () => {
    const v = loopSel.value;
    if (!v) setLoop(null);
    else if (v[0] === "b") { const b = D.bouts.find((x) => "b" + x.bout === v); setLoop([b.start, b.end]); }
    else { const r = D.strides[Number(v.slice(1))]; setLoop([r.start_frame, r.end_frame]); }
    draw();
  });
  function jumpToStride(i) {
    const r = D.strides[i]; if (!r) return;
    let opt = loopSel.querySelector(`option[value='s${i}']`);
    if (!opt) { opt = document.createElement("option"); opt.value = "s" + i; opt.textContent = `stride ${i}`; loopSel.appendChild(opt); }
    loopSel.value = "s" + i; setLoop([r.start_frame, r.end_frame]); seek(r.start_frame);
    document.getElementById("viewer").scrollIntoView({ behavior: "instant", block: "start" });
  }
  document.querySelectorAll("[data-stride]").forEach((el) => el.addEventListener("click", (e) => {
    e.preventDefault(); jumpToStride(Number(el.dataset.stride)); }));
  strip.addEventListener("click", (e) => {
    const r = strip.getBoundingClientRect(), L = 28;
    const fx = (e.clientX - r.left) * strip.width / r.width;
    seek((fx - L) / (strip.width - L - 4) * D.frames);
  });
  let drag = null;
  skel.addEventListener("pointerdown", (e) => { if (!VID) drag = [e.clientX, e.clientY, V.yaw, V.pitch]; });
  window.addEventListener("pointerup", () => { drag = null; });
  window.addEventListener("pointermove", (e) => { if (!drag) return;
    V.yaw = drag[2] + (e.clientX - drag[0]) * 0.01;
    V.pitch = Math.max(-1.4, Math.min(1.4, drag[3] + (e.clientY - drag[1]) * 0.01)); drawSkeleton(); });
  window.mkmViewer = { seek, play, jumpToStride, state: () => ({ frame: V.frame, drawn: V.drawn,
    cursorX: V.cursorX, playing: V.playing, loop: V.loop,
    video: VID ? { shown: skel.dataset.video, kept: VID.frames.length } : null }) };
  draw();
})();
