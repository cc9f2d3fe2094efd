// caveswarm's offline 3D viewer: a mission (coverage, team, radio over time) or a cave alone.
// Plain script over the vendored three.js bundle (window.THREE). The Python side
// (caveswarm/viz/viewer.py) writes the data into the page: #cs-meta (JSON) and #cs-data
// (gzip, base64: the typed arrays that meta.arrays describes). No network is used.
"use strict";
(function () {
  const T = THREE;
  const meta = JSON.parse(document.getElementById("cs-meta").textContent);
  // Milliseconds since navigation at each stage of the start (read by the benchmark).
  const api = { ready: false, error: null, timings: { script: performance.now() } };
  window.caveswarmViewer = api;

  // ---- data ------------------------------------------------------------------------------
  async function unpack() {
    const text = document.getElementById("cs-data").textContent.trim();
    const bin = atob(text);
    const raw = new Uint8Array(bin.length); // (Uint8Array.from with a map is 100x slower)
    for (let i = 0; i < bin.length; i++) raw[i] = bin.charCodeAt(i);
    const stream = new Blob([raw]).stream().pipeThrough(new DecompressionStream("gzip"));
    const buf = await new Response(stream).arrayBuffer();
    const kinds = { f4: Float32Array, u4: Uint32Array, i4: Int32Array, u2: Uint16Array,
                    i2: Int16Array, u1: Uint8Array };
    const out = {};
    for (const [name, a] of Object.entries(meta.arrays)) {
      out[name] = new kinds[a.dtype](buf, a.offset, a.length);
    }
    return out;
  }

  // Colours arrive as sRGB hex; vertex colours are linear in three.js's colour management.
  const linear = (hex) => new T.Color(hex); // Color(hex) converts sRGB to the working space
  function rampColour(stops, x, target) {
    // stops: sRGB hex list evenly spaced over [0, 1]
    const n = stops.length - 1;
    const u = Math.min(Math.max(x, 0), 1) * n;
    const k = Math.min(Math.floor(u), n - 1);
    const a = rampCache(stops)[k], b = rampCache(stops)[k + 1], f = u - k;
    target[0] = a.r + (b.r - a.r) * f;
    target[1] = a.g + (b.g - a.g) * f;
    target[2] = a.b + (b.b - a.b) * f;
  }
  const _ramps = new Map();
  function rampCache(stops) {
    let r = _ramps.get(stops);
    if (!r) { r = stops.map(linear); _ramps.set(stops, r); }
    return r;
  }

  // ---- scene -----------------------------------------------------------------------------
  const root = document.getElementById("cs-view");
  const renderer = new T.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  root.appendChild(renderer.domElement);
  const scene = new T.Scene();
  scene.background = new T.Color(meta.colours.background);
  const camera = new T.PerspectiveCamera(45, 1, 0.05, 1e5);
  camera.up.set(0, 0, 1); // z is up in the cave's coordinates
  const controls = new T.OrbitControls(camera, renderer.domElement);
  controls.enableDamping = false;
  controls.screenSpacePanning = true;
  scene.add(new T.HemisphereLight(0xffffff, 0x8a8070, 1.6));
  const sun = new T.DirectionalLight(0xffffff, 1.4);
  scene.add(sun);
  scene.add(sun.target);

  let data, caveMesh, faceColour, shaded = true, mode = meta.modes ? meta.modes[0].key : null;
  let tNow = 0, frame = 0, playing = false;
  const dyn = {}; // objects that change with time

  function resize() {
    const w = root.clientWidth, h = root.clientHeight;
    renderer.setSize(w, h, false);
    renderer.domElement.style.width = w + "px";
    renderer.domElement.style.height = h + "px";
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    render();
  }

  function buildCave() {
    // Non-indexed geometry: each face owns its three vertices, so a face has one colour.
    const V = data.vertices, F = data.faces, nf = F.length / 3;
    const pos = new Float32Array(nf * 9);
    for (let f = 0; f < nf; f++) {
      for (let c = 0; c < 3; c++) {
        const v = F[3 * f + c];
        pos[9 * f + 3 * c] = V[3 * v];
        pos[9 * f + 3 * c + 1] = V[3 * v + 1];
        pos[9 * f + 3 * c + 2] = V[3 * v + 2];
      }
    }
    const geo = new T.BufferGeometry();
    geo.setAttribute("position", new T.BufferAttribute(pos, 3));
    geo.computeVertexNormals();
    faceColour = new Float32Array(nf * 9);
    geo.setAttribute("color", new T.BufferAttribute(faceColour, 3));
    geo.computeBoundingSphere();
    geo.computeBoundingBox();
    const mats = {
      lit: new T.MeshLambertMaterial({ vertexColors: true, side: T.BackSide }),
      flat: new T.MeshBasicMaterial({ vertexColors: true, side: T.BackSide }),
    };
    caveMesh = new T.Mesh(geo, mats.lit);
    caveMesh.userData.mats = mats;
    scene.add(caveMesh);
  }

  function setNearWalls(show) {
    const side = show ? T.DoubleSide : T.BackSide;
    for (const m of Object.values(caveMesh.userData.mats)) { m.side = side; m.needsUpdate = true; }
    render();
  }

  function setShaded(on) {
    shaded = on;
    caveMesh.material = caveMesh.userData.mats[on ? "lit" : "flat"];
    render();
  }

  // ---- colouring of the walls ----------------------------------------------------------
  const C = meta.colours;
  function paintFaces() {
    const nf = data.faces.length / 3, rgb = [0, 0, 0];
    const other = linear(C.other), none = linear(C.not_imaged), img = linear(C.imaged),
          del = linear(C.delivered);
    const passages = C.passages.map(linear);
    for (let f = 0; f < nf; f++) {
      let col = null;
      if (meta.kind === "cave") {
        col = mode === "passage" ? passages[data.face_passage[f] % passages.length] : other;
      } else if (!data.target[f]) {
        col = other;
      } else if (mode === "cover") {
        col = data.delivered_t[f] <= tNow ? del : data.imaged_t[f] <= tNow ? img : none;
      } else if (data.delivered_t[f] <= tNow) {
        if (mode === "res") {
          const r = meta.res_scale; // log scale from the finest to the target resolution
          const x = Math.log(data.res[f] / r.lo) / Math.log(r.hi / r.lo);
          rampColour(C.ramp, x, rgb);
        } else {
          rampColour(C.ramp, data.delivered_t[f] / Math.max(meta.t_end_s, 1e-9), rgb);
        }
      } else {
        col = none;
      }
      if (col) { rgb[0] = col.r; rgb[1] = col.g; rgb[2] = col.b; }
      for (let k = 0; k < 3; k++) {
        faceColour[9 * f + 3 * k] = rgb[0];
        faceColour[9 * f + 3 * k + 1] = rgb[1];
        faceColour[9 * f + 3 * k + 2] = rgb[2];
      }
    }
    caveMesh.geometry.attributes.color.needsUpdate = true;
  }

  // ---- markers ---------------------------------------------------------------------------
  function discTexture(shape, colour) {
    const s = 64, cv = document.createElement("canvas");
    cv.width = cv.height = s;
    const g = cv.getContext("2d");
    g.fillStyle = colour; g.strokeStyle = "#000"; g.lineWidth = 5;
    g.beginPath();
    if (shape === "x") {
      g.lineWidth = 14; g.strokeStyle = colour; g.lineCap = "round";
      g.moveTo(12, 12); g.lineTo(52, 52); g.moveTo(52, 12); g.lineTo(12, 52); g.stroke();
    } else if (shape === "tri") {
      g.moveTo(32, 6); g.lineTo(58, 54); g.lineTo(6, 54); g.closePath(); g.fill(); g.stroke();
    } else if (shape === "diamond") {
      g.moveTo(32, 4); g.lineTo(60, 32); g.lineTo(32, 60); g.lineTo(4, 32); g.closePath();
      g.fill(); g.stroke();
    } else {
      g.arc(32, 32, 26, 0, 2 * Math.PI); g.fill(); g.stroke();
    }
    return new T.CanvasTexture(cv);
  }

  function marker(xyz, shape, colour, px) {
    const m = new T.Sprite(new T.SpriteMaterial({ map: discTexture(shape, colour),
      sizeAttenuation: false, depthTest: false, transparent: true }));
    m.position.set(xyz[0], xyz[1], xyz[2]);
    m.userData.px = px;
    m.renderOrder = 10;
    scene.add(m);
    return m;
  }

  // Sprites sized in screen pixels: scale is a fraction of the view height.
  function sizeSprites() {
    const h = Math.max(root.clientHeight, 1);
    scene.traverse((o) => {
      if (o.isSprite && o.userData.px) {
        const s = (o.userData.px / h) * Math.tan((camera.fov * Math.PI) / 360) * 2;
        o.scale.set(s, s, 1);
      }
    });
  }

  const labels = [];
  function label(xyz, text, cls) {
    const el = document.createElement("div");
    el.className = "cs-label " + (cls || "");
    el.textContent = text;
    document.getElementById("cs-labels").appendChild(el);
    labels.push({ el, p: new T.Vector3(xyz[0], xyz[1], xyz[2]) });
    return el;
  }
  function placeLabels() {
    const w = root.clientWidth, h = root.clientHeight, v = new T.Vector3();
    for (const L of labels) {
      v.copy(L.p).project(camera);
      const off = v.z > 1 || v.z < -1 || L.el.dataset.hidden === "1";
      L.el.style.display = off ? "none" : "block";
      L.el.style.transform = `translate(${((v.x + 1) / 2) * w + 8}px, ${((1 - v.y) / 2) * h - 8}px)`;
    }
  }

  function polyline(xyz, colour, opts) {
    const geo = new T.BufferGeometry();
    geo.setAttribute("position", new T.BufferAttribute(xyz, 3));
    if (opts && opts.colours) geo.setAttribute("color", new T.BufferAttribute(opts.colours, 3));
    const mat = new T.LineBasicMaterial({ color: opts && opts.colours ? 0xffffff : colour,
      vertexColors: !!(opts && opts.colours), depthTest: !(opts && opts.onTop),
      transparent: !!(opts && opts.onTop) });
    const line = new ((opts && opts.segments) ? T.LineSegments : T.Line)(geo, mat);
    if (opts && opts.onTop) line.renderOrder = 5;
    scene.add(line);
    return line;
  }

  function buildCommon() {
    for (const b of meta.bases) {
      marker(b.xyz, b.shape, b.colour, 16);
      label(b.xyz, b.name, "cs-base");
    }
    if (meta.skylight) label(meta.skylight.xyz, meta.skylight.name, "cs-sky");
    for (const p of meta.passages) {
      const xyz = data["centre_" + p.index];
      const cl = data["clear_" + p.index];
      let colours = null;
      if (cl) {
        colours = new Float32Array(cl.length * 3);
        const rgb = [0, 0, 0], s = meta.clear_scale;
        for (let k = 0; k < cl.length; k++) {
          rampColour(C.ramp, (cl[k] - s.lo) / Math.max(s.hi - s.lo, 1e-9), rgb);
          colours.set(rgb, 3 * k);
        }
      }
      const line = polyline(xyz, C.centreline, { colours, onTop: meta.kind === "cave" });
      line.visible = meta.kind === "cave";
      line.userData.centreline = true;
      if (meta.kind === "cave") {
        const mid = Math.floor(xyz.length / 6) * 3;
        label([xyz[mid], xyz[mid + 1], xyz[mid + 2]], p.name, "cs-passage");
      }
    }
  }

  // ---- mission: team, radio, faults ------------------------------------------------------
  function buildMission() {
    const N = meta.n_robots;
    dyn.tracks = [];
    for (let i = 0; i < N; i++) {
      const a = data.track_offsets[i], b = data.track_offsets[i + 1];
      const line = polyline(data.track_xyz.subarray(3 * a, 3 * b), meta.robot_colours[i]);
      line.userData.t = data.track_t.subarray(a, b);
      dyn.tracks.push(line);
    }
    dyn.robots = [];
    for (let i = 0; i < N; i++) dyn.robots.push(marker([0, 0, 0], "disc", meta.robot_colours[i], 11));
    dyn.failed = [];
    for (let i = 0; i < N; i++) {
      const m = marker([0, 0, 0], "x", C.failed, 18);
      m.visible = false;
      dyn.failed.push(m);
    }
    dyn.mute = [];
    for (let i = 0; i < N; i++) {
      const m = marker([0, 0, 0], "x", C.radio_lost, 14);
      m.visible = false;
      dyn.mute.push(m);
    }
    const maxLinks = meta.max_links;
    const mk = (colour) => {
      const geo = new T.BufferGeometry();
      geo.setAttribute("position", new T.BufferAttribute(new Float32Array(maxLinks * 6), 3));
      const l = new T.LineSegments(geo, new T.LineBasicMaterial({ color: colour,
        depthTest: false, transparent: true, opacity: 0.9 }));
      l.renderOrder = 6;
      scene.add(l);
      return l;
    };
    dyn.links = mk(C.link);
    dyn.routes = mk(C.route);
    dyn.rocks = meta.rockfalls.map((r) => {
      const m = marker(r.xyz, "tri", C.rockfall, 18);
      const el = label(r.xyz, "rock fall", "cs-rock");
      return { r, m, el };
    });
  }

  function nodeXYZ(k, node, out) {
    if (node < 2) { const b = meta.bases[node].xyz; out[0] = b[0]; out[1] = b[1]; out[2] = b[2]; return; }
    const j = (k * meta.n_robots + node - 2) * 3;
    out[0] = data.robot_pos[j]; out[1] = data.robot_pos[j + 1]; out[2] = data.robot_pos[j + 2];
  }

  function fillSegments(lines, k, pairsOf) {
    const pos = lines.geometry.attributes.position.array, a = [0, 0, 0], b = [0, 0, 0];
    let n = 0;
    pairsOf(k, (u, v) => {
      nodeXYZ(k, u, a); nodeXYZ(k, v, b);
      pos.set(a, 6 * n); pos.set(b, 6 * n + 3); n++;
    });
    lines.geometry.setDrawRange(0, 2 * n);
    lines.geometry.attributes.position.needsUpdate = true;
    lines.geometry.computeBoundingSphere();
    return n;
  }

  function showFrame(k) {
    const N = meta.n_robots;
    for (let i = 0; i < N; i++) {
      const j = (k * N + i) * 3, st = data.robot_status[k * N + i];
      const p = [data.robot_pos[j], data.robot_pos[j + 1], data.robot_pos[j + 2]];
      dyn.robots[i].position.set(p[0], p[1], p[2]);
      // active (1) or radio lost (3); stowed robots wait on the rim at Base 0
      dyn.robots[i].visible = st === 1 || st === 3;
      dyn.failed[i].position.set(p[0], p[1], p[2]);
      dyn.failed[i].visible = st === 2;
      dyn.mute[i].position.set(p[0], p[1], p[2]);
      dyn.mute[i].visible = st === 3;
      const tt = dyn.tracks[i].userData.t;
      let lo = 0, hi = tt.length; // vertices with t <= now
      while (lo < hi) { const m = (lo + hi) >> 1; if (tt[m] <= tNow) lo = m + 1; else hi = m; }
      dyn.tracks[i].geometry.setDrawRange(0, lo);
    }
    const off = data.link_offsets;
    const nl = fillSegments(dyn.links, k, (k, cb) => {
      for (let e = off[k]; e < off[k + 1]; e++) cb(data.link_pairs[2 * e], data.link_pairs[2 * e + 1]);
    });
    const nr = fillSegments(dyn.routes, k, (k, cb) => {
      const M = N + 2;
      for (let v = 1; v < M; v++) {
        const u = data.route_next[k * M + v];
        if (u >= 0 && (v === 1 || data.robot_status[k * N + v - 2] === 1)) cb(v, u);
      }
    });
    for (const R of dyn.rocks) {
      const on = R.r.t_s <= tNow;
      R.m.visible = on;
      R.el.dataset.hidden = on ? "0" : "1";
    }
    let active = 0, failed = 0, mute = 0;
    for (let i = 0; i < N; i++) {
      const st = data.robot_status[k * N + i];
      active += st === 1 || st === 3; failed += st === 2; mute += st === 3;
    }
    return { links: nl, routed: nr, active, failed, mute };
  }

  function curveAt(t) {
    const ct = data.curve_t;
    let lo = 0, hi = ct.length;
    while (lo < hi) { const m = (lo + hi) >> 1; if (ct[m] <= t) lo = m + 1; else hi = m; }
    const j = Math.max(lo - 1, 0);
    return { imaged: data.curve_imaged[j], delivered: data.curve_delivered[j] };
  }

  function hms(t) {
    t = Math.round(t);
    const h = Math.floor(t / 3600), m = Math.floor(t / 60) % 60, s = t % 60;
    return `${h}:${String(m).padStart(2, "0")}:${String(s).padStart(2, "0")}`;
  }

  function setFrame(k) {
    frame = Math.max(0, Math.min(k, data.frame_t.length - 1));
    tNow = data.frame_t[frame];
    document.getElementById("cs-slider").value = String(frame);
    paintFaces();
    const s = showFrame(frame);
    const c = curveAt(tNow);
    api.delivered = c.delivered;
    api.imaged = c.imaged;
    api.t = tNow;
    document.getElementById("cs-clock").textContent = hms(tNow);
    document.getElementById("cs-delivered").textContent = (100 * c.delivered).toFixed(1) + " %";
    document.getElementById("cs-imaged").textContent = (100 * c.imaged).toFixed(1) + " %";
    document.getElementById("cs-team").textContent =
      `${s.active} in the cave, ${s.failed} failed` + (s.mute ? `, ${s.mute} without radio` : "") +
      `; ${s.links} links, ${s.routed} routed to Base 0`;
    render();
  }

  // ---- views -----------------------------------------------------------------------------
  function look(from, to) {
    camera.position.set(from[0], from[1], from[2]);
    controls.target.set(to[0], to[1], to[2]);
    const d = Math.hypot(from[0] - to[0], from[1] - to[1], from[2] - to[2]);
    camera.near = Math.max(d / 2000, 0.02);
    camera.far = Math.max(d * 50, 1e4);
    camera.updateProjectionMatrix();
    controls.update();
    const dir = new T.Vector3(-0.3, -0.5, 1).normalize().multiplyScalar(d);
    sun.position.copy(camera.position).add(dir);
    sun.target.position.copy(controls.target);
    render();
  }
  function setView(key) {
    const v = meta.views.find((v) => v.key === key) || meta.views[0];
    look(v.from, v.to);
    for (const b of document.querySelectorAll("#cs-views button")) {
      b.classList.toggle("on", b.dataset.key === v.key);
    }
  }

  // ---- legend ----------------------------------------------------------------------------
  function legend() {
    const el = document.getElementById("cs-legend");
    const m = meta.modes ? meta.modes.find((m) => m.key === mode) : null;
    const sw = (c, t) => `<div><span class="sw" style="background:${c}"></span>${t}</div>`;
    const ramp = `linear-gradient(to right, ${C.ramp.join(",")})`;
    let html = "";
    if (meta.kind === "cave") {
      html += `<div class="bar" style="background:${ramp}"></div>` +
        `<div class="ticks"><span>${meta.clear_scale.lo.toFixed(2)} m</span>` +
        `<span>centreline clearance</span><span>${meta.clear_scale.hi.toFixed(2)} m</span></div>`;
      if (mode === "passage") meta.passages.forEach((p) => { html += sw(C.passages[p.index % C.passages.length], p.name); });
      else html += sw(C.other, "cave wall");
    } else if (m && m.key === "cover") {
      html += sw(C.delivered, "delivered to Base 0") + sw(C.imaged, "imaged, not yet delivered") +
        sw(C.not_imaged, "not imaged") + sw(C.other, "not a target wall");
    } else if (m) {
      html += `<div class="bar" style="background:${ramp}"></div><div class="ticks">` +
        `<span>${m.lo}</span><span>${m.unit}</span><span>${m.hi}</span></div>` +
        sw(C.not_imaged, "not delivered yet") + sw(C.other, "not a target wall");
    }
    if (meta.kind === "mission") {
      const ln = (c, t) => `<div><span class="ln" style="background:${c}"></span>${t}</div>`;
      const mk = (c, g, t) => `<div><span class="mk" style="color:${c}">${g}</span>${t}</div>`;
      html += "<h4>marks</h4>" + mk("#dddddd", "●", "robot (its arcs in its colour)") +
        ln(C.link, "radio link") + ln(C.route, "route to Base 0") +
        mk(C.failed, "✕", "failed robot") + mk(C.radio_lost, "✕", "radio lost") +
        mk(C.rockfall, "▲", "rock fall (passage closed)");
    }
    el.innerHTML = html;
  }

  // ---- UI --------------------------------------------------------------------------------
  let pending = false;
  function render() {
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => {
      pending = false;
      sizeSprites();
      renderer.render(scene, camera);
      placeLabels();
    });
  }
  api.renderNow = () => { sizeSprites(); renderer.render(scene, camera); placeLabels(); };

  function buildUI() {
    document.getElementById("cs-title").textContent = meta.title;
    document.getElementById("cs-sub").textContent = meta.subtitle;
    const views = document.getElementById("cs-views");
    for (const v of meta.views) {
      const b = document.createElement("button");
      b.textContent = v.name; b.dataset.key = v.key; b.title = v.help || "";
      b.onclick = () => setView(v.key);
      views.appendChild(b);
    }
    const modes = document.getElementById("cs-modes");
    for (const m of meta.modes || []) {
      const id = "cs-mode-" + m.key;
      modes.insertAdjacentHTML("beforeend",
        `<label><input type="radio" name="cs-mode" id="${id}" value="${m.key}"` +
        `${m.key === mode ? " checked" : ""}> ${m.name}</label>`);
      document.getElementById(id).onchange = () => { mode = m.key; legend(); refresh(); };
    }
    document.getElementById("cs-near").onchange = (e) => setNearWalls(e.target.checked);
    document.getElementById("cs-shade").onchange = (e) => setShaded(e.target.checked);
    const cl = document.getElementById("cs-centre");
    cl.checked = meta.kind === "cave";
    cl.onchange = (e) => {
      scene.traverse((o) => { if (o.userData.centreline) o.visible = e.target.checked; });
      render();
    };
    if (meta.kind === "mission") {
      const s = document.getElementById("cs-slider");
      s.max = String(data.frame_t.length - 1);
      s.oninput = () => { stop(); setFrame(parseInt(s.value, 10)); };
      document.getElementById("cs-play").onclick = () => (playing ? stop() : play());
      const show = (id, on) => { dyn[id].visible = on; render(); };
      document.getElementById("cs-links").onchange = (e) => show("links", e.target.checked);
      document.getElementById("cs-routes").onchange = (e) => show("routes", e.target.checked);
      document.getElementById("cs-tracks").onchange = (e) => {
        dyn.tracks.forEach((t) => { t.visible = e.target.checked; }); render();
      };
    } else {
      for (const id of ["cs-time", "cs-stats", "cs-mission-toggles"]) {
        document.getElementById(id).style.display = "none";
      }
    }
    legend();
  }

  function refresh() {
    if (meta.kind === "mission") setFrame(frame);
    else { paintFaces(); render(); }
  }

  let timer = null;
  function play() {
    playing = true;
    document.getElementById("cs-play").textContent = "❚❚ pause";
    if (frame >= data.frame_t.length - 1) setFrame(0);
    const step = () => {
      if (!playing) return;
      if (frame >= data.frame_t.length - 1) { stop(); return; }
      setFrame(frame + 1);
      timer = setTimeout(step, 1000 / meta.fps);
    };
    timer = setTimeout(step, 1000 / meta.fps);
  }
  function stop() {
    playing = false;
    clearTimeout(timer);
    document.getElementById("cs-play").textContent = "▶ play";
  }

  // ---- test and automation hooks -----------------------------------------------------------
  api.setFrame = (k) => { setFrame(k); api.renderNow(); return api.state(); };
  api.setMode = (m) => { mode = m; legend(); refresh(); api.renderNow(); };
  api.setView = (k) => { setView(k); api.renderNow(); };
  api.setShaded = (on) => { setShaded(on); api.renderNow(); };
  // Overlays on or off: tracks, links, routes, robots, labels (tests hide them to see walls).
  api.show = (what, on) => {
    if (what === "tracks") dyn.tracks.forEach((t) => { t.visible = on; });
    else if (what === "robots") dyn.robots.forEach((r) => { r.visible = on && r.visible; });
    else if (what === "labels") document.getElementById("cs-labels").style.display = on ? "" : "none";
    else if (dyn[what]) dyn[what].visible = on;
    api.renderNow();
  };
  api.state = () => ({ frame, frames: data.frame_t ? data.frame_t.length : 0, t: tNow,
    delivered: api.delivered, imaged: api.imaged,
    text: meta.kind === "mission" ? document.getElementById("cs-delivered").textContent : "" });
  // Which wall class each of a grid of screen points shows (the face under it, by a ray from
  // the camera), so a test can compare the screenshot's pixels with what belongs there.
  api.probe = (nx, ny) => {
    api.renderNow();
    const w = root.clientWidth, h = root.clientHeight, out = [];
    const rc = new T.Raycaster(), ndc = new T.Vector2();
    for (let a = 0; a < nx; a++) {
      for (let b = 0; b < ny; b++) {
        const x = Math.round(((a + 0.5) / nx) * w), y = Math.round(((b + 0.5) / ny) * h);
        if (document.elementFromPoint(x, y) !== renderer.domElement) {
          out.push({ x, y, cls: "covered" }); // under a panel of the page
          continue;
        }
        ndc.set((x / w) * 2 - 1, 1 - (y / h) * 2);
        rc.setFromCamera(ndc, camera);
        const hit = rc.intersectObject(caveMesh, false)[0];
        if (!hit) { out.push({ x, y, cls: "background" }); continue; }
        const f = hit.faceIndex;
        let cls = "other";
        if (meta.kind === "mission" && data.target[f]) {
          cls = data.delivered_t[f] <= tNow ? "delivered" : data.imaged_t[f] <= tNow ? "imaged" : "not_imaged";
        }
        out.push({ x, y, cls, face: f, dist: hit.distance });
      }
    }
    return out;
  };

  // ---- start -----------------------------------------------------------------------------
  (async () => {
    try {
      data = await unpack();
      api.timings.unpacked = performance.now();
      buildCave();
      api.timings.mesh = performance.now();
      buildCommon();
      if (meta.kind === "mission") buildMission();
      buildUI();
      api.timings.built = performance.now();
      window.addEventListener("resize", resize);
      controls.addEventListener("change", render);
      resize();
      setView(meta.views[0].key);
      if (meta.kind === "mission") setFrame(data.frame_t.length - 1);
      else { paintFaces(); }
      api.timings.painted = performance.now();
      api.renderNow();
      renderer.getContext().finish(); // the first frame drawn, not just queued
      api.timings.drawn = performance.now();
      api.ready = true;
      document.body.classList.add("cs-ready");
    } catch (err) {
      api.error = String(err && err.stack ? err.stack : err);
      console.error("caveswarm viewer: " + api.error);
      document.getElementById("cs-sub").textContent = "could not show the data: " + err;
    }
  })();
})();
