"""The review page's 3-D view of wing.glb and its style sheet (text constants and the HTML).

The view runs on three.js r147 (vendored in ``fabgen/stages/vendor/three``, classic scripts, so
the page works from ``file://``); the model comes from ``wing-glb.js`` (the GLB as base64).

* **Kinds.** Every mesh gets a kind: its glTF ``extras.kind`` (on the node or a parent) when
  there is one, else by its name (:data:`KINDS`: ``RU@3`` rib upper half, ``RL@3`` lower,
  ``tube``, ``tip_cap``, ``skin``, ...), else the kind parts.json gives its type, else "other".
  The legend lists the kinds present with their colour (the mesh's own vertex colour, the
  colours of :data:`fabgen.io.mesh.KIND_COLOURS`) and count, each with a toggle; the skin starts
  hidden and shows translucent.
* **Framing.** The camera is fitted to the model's bounding box whatever its units and up axis:
  the box's thinnest side is the wing's thickness (up), its longest the span (the tip cap's end
  away from the camera); so wing.glb in mm with z up and in metres with y up (glTF's convention)
  both come out framed, upright and seen from the same side.
* **Picking.** A click (not a drag) on a part names it (instance, type, kind, a link to its
  card). The page's "3-D" buttons and ``#show=RU@3,SU@1`` in the address select parts, fade the
  rest and frame them (a pair that meets, as a clash does: where they meet, each in its own
  colour); ``#pick-at=FX,FY`` (fractions of the view) picks as a click there would. The console
  gets one ``fabgen-viewer:`` line when the model is loaded and one per pick.
"""

from __future__ import annotations

#: (kind, legend label, one of them, instance-name pattern (JS regex), shown at first), in the
#: legend's order
KINDS = (
    ("rib_upper", "rib upper halves", "rib upper half", "^RU@", True),
    ("rib_lower", "rib lower halves", "rib lower half", "^RL@", True),
    ("stringer_upper", "stringer upper halves", "stringer upper half", "^SU@", True),
    ("stringer_lower", "stringer lower halves", "stringer lower half", "^SL@", True),
    ("rib_inner", "rib interior courses", "rib interior course", "^RI\\d+@", True),
    ("stringer_inner", "stringer interior courses", "stringer interior course", "^SI\\d+@",
     True),
    ("spar_sheet", "spar sheet", "spar-sheet piece", "^SP\\d*@", True),
    ("tip_cap", "tip cap", "tip cap", "^tip_cap", True),
    ("torque_tube", "torque tube", "torque tube", "^tube", True),
    ("hardware", "hardware", "hardware", "^(tie|pin|collar|bolt|nut|hardware)", True),
    ("skin", "skin (Kapton, translucent)", "skin", "^skin", False),
    ("other", "other", "part", "", True),
)

CSS = """
body{font:14px/1.45 system-ui,sans-serif;margin:0;color:#222;background:#fafaf8}
main{max-width:1240px;margin:0 auto;padding:0.5em 1.5em 3em}
h1{font-size:1.45em;margin:0.6em 0 0.2em} h2{font-size:1.18em;margin:1.8em 0 0.5em;
border-bottom:1px solid #ddd;padding-bottom:2px} h3{font-size:1.02em;margin:1.2em 0 0.4em}
a{color:#1a5fb4} nav{font-size:13px;margin:0.3em 0 1em} nav a{margin-right:0.9em}
.status{display:flex;flex-wrap:wrap;gap:8px;margin:0.6em 0}
.status a{display:block;padding:6px 12px;border-radius:6px;border:1px solid #ccc;background:#fff;
text-decoration:none;color:#222} .status a.bad{border-color:#d62728;background:#fdeeee}
.status a.good{border-color:#2e8b3d;background:#eef8ef} .status b{display:block;font-size:12px;
font-weight:600;color:#666}
.error{color:#c01c28;font-weight:600}.warning{color:#b35c00}.info{color:#1f6fb4}
.ok{color:#2e7d32}.neutral{color:#666}
.scroll{overflow-x:auto;max-width:100%}
.scroll.tall{max-height:30em;overflow-y:auto;border-bottom:1px solid #ddd}
.scroll.tall thead th{position:sticky;top:0}
table.data{border-collapse:collapse;font-size:13px;margin:0.3em 0 0.8em;background:#fff}
table.data th,table.data td{border:1px solid #d8d8d8;padding:2px 7px;vertical-align:top}
table.data th{background:#f0f0ec;text-align:left;white-space:nowrap}
table.data td.n,table.data th.n{text-align:right;white-space:nowrap;
font-variant-numeric:tabular-nums}
table.data tfoot td{font-weight:600;background:#f6f6f2}
table.data tr.group td{background:#f3f6fa;font-style:italic;color:#444}
table.findings td:first-child{white-space:nowrap}
table.verify td:nth-child(4){white-space:nowrap}
ul.checked{font-size:13px;color:#444;margin:0.2em 0 0.6em}
button.show3d{white-space:nowrap;font-size:11px;padding:0 5px;margin-left:2px;cursor:pointer;
border:1px solid #999;border-radius:3px;background:#fff} button.show3d:hover{background:#ffe9a8}
a.pname,span.pname{font-family:ui-monospace,monospace;font-size:12.5px}
.grid{display:flex;flex-wrap:wrap;gap:14px}
.card{border:1px solid #ccc;border-radius:6px;padding:8px;width:360px;background:#fff}
.card:target{outline:3px solid #f5c211}
.card img{width:100%;max-height:320px;object-fit:contain;background:#fafafa;border:1px solid #eee}
.card table{font-size:12px;border-collapse:collapse;width:100%}
.card td{padding:1px 4px;border-bottom:1px solid #f0f0f0}
ul.findings{font-size:12px;padding-left:1.2em;margin:4px 0}
.viewer-wrap{position:relative;max-width:1240px}
#viewer{width:100%;height:600px;border:1px solid #ccc;background:#f4f4f0}
#viewer canvas{display:block}
.legend{position:absolute;top:8px;right:8px;background:rgba(255,255,255,0.93);border:1px solid #ccc;
border-radius:6px;padding:6px 10px;font-size:12.5px;min-width:13em}
.legend label{display:block;white-space:nowrap;cursor:pointer}
.legend .sw,.pick .sw{display:inline-block;width:11px;height:11px;border:1px solid #555;
margin:0 4px;vertical-align:-1px} .legend input[type=text]{width:12em;font-size:12px;margin-top:4px}
.legend button{font-size:12px;margin-top:4px}
.pick{position:absolute;left:8px;bottom:8px;background:rgba(255,255,255,0.93);border:1px solid #ccc;
border-radius:6px;padding:4px 10px;font-size:13px;max-width:60%}
"""

VIEWER_HTML = """
<div class='viewer-wrap'><div id='viewer'></div>
<div class='legend' id='viewer-legend'><b>Show</b><div id='legend-rows'></div>
<input type='text' id='view-find' placeholder='find: RU@3, SU1 …' aria-label='find parts'><br>
<button type='button' id='view-clear'>clear selection</button>
<button type='button' id='view-reset'>reset view</button></div>
<div class='pick' id='viewer-info'>click a part to name it</div></div>
<p id='viewer-note' class='neutral'>loading wing.glb …</p>
"""

VIEWER_JS = r"""
(function () {
  'use strict';
  const data = JSON.parse(document.getElementById('fabgen-data').textContent);
  const box = document.getElementById('viewer');
  const note = document.getElementById('viewer-note');
  const info = document.getElementById('viewer-info');
  const say = function (text) { note.textContent = text; };
  if (!window.THREE || !THREE.GLTFLoader || !THREE.OrbitControls || !window.FABGEN_WING_GLB) {
    say('the 3-D view could not load its scripts (vendor/, wing-glb.js)');
    return;
  }
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
  } catch (e) {
    say('this browser gives the page no WebGL: the 3-D view needs it (' + e.message + ')');
    return;
  }
  const V3 = THREE.Vector3;
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setSize(box.clientWidth, box.clientHeight);
  renderer.setClearColor(0xf4f4f0);
  renderer.outputEncoding = THREE.sRGBEncoding;
  box.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  const hemi = new THREE.HemisphereLight(0xffffff, 0x707078, 0.85);
  const sun = new THREE.DirectionalLight(0xffffff, 0.75);
  scene.add(hemi, sun, sun.target, new THREE.AmbientLight(0xffffff, 0.25));
  const camera = new THREE.PerspectiveCamera(35, box.clientWidth / box.clientHeight, 0.1, 1e6);
  let controls = null;
  const render = function () { renderer.render(scene, camera); };

  const kinds = new Map();  // kind -> {label, re, on, meshes, material, swatch}
  data.kinds.forEach(function (k) {
    kinds.set(k[0], {kind: k[0], label: k[1], one: k[2], re: k[3] ? new RegExp(k[3]) : null,
                     on: k[4], meshes: []});
  });
  const meshes = [];
  const marks = ['#ffb000', '#00b8d4'];  // the first and the second part of a pair selected
  const highlights = marks.map(function (hex) {
    return new THREE.MeshStandardMaterial({color: new THREE.Color(hex).convertSRGBToLinear(),
      emissive: new THREE.Color(hex).multiplyScalar(0.15), metalness: 0, roughness: 0.6,
      side: THREE.DoubleSide, flatShading: true});
  });
  const faded = new THREE.MeshBasicMaterial({color: 0x9a9a9a, transparent: true, opacity: 0.15,
    depthWrite: false, side: THREE.DoubleSide});
  let selected = new Map();  // mesh -> its highlight
  let fading = false;  // the rest faded: a selection from the page (a part deep inside)

  function nameOf(o) {
    for (let p = o; p; p = p.parent) if (p.name) return p.name;
    return '';
  }
  function kindOf(o, name) {
    for (let p = o; p; p = p.parent) {
      if (p.userData && typeof p.userData.kind === 'string') return p.userData.kind;
    }
    for (const k of kinds.values()) if (k.re && k.re.test(name)) return k.kind;
    const known = data.parts[name];  // a lower half cut from its upper's type: named RL@
    if (known && kinds.has(known[1])) return known[1];
    return 'other';
  }
  function colourOf(mesh) {  // the mesh's own colour (vertex colours are sRGB bytes), linear
    const c = new THREE.Color(0.6, 0.6, 0.6);
    const a = mesh.geometry.getAttribute('color');
    if (a) {
      let s = 1;
      if (a.normalized && a.array instanceof Uint8Array) s = 255;
      else if (a.normalized && a.array instanceof Uint16Array) s = 65535;
      c.setRGB(a.array[0] / s, a.array[1] / s, a.array[2] / s).convertSRGBToLinear();
    } else if (mesh.material && mesh.material.color) {
      c.copy(mesh.material.color);
    }
    return c;
  }
  function materialFor(k, colour) {
    if (k.kind === 'skin') {
      const kapton = new THREE.Color(0xd89a2b).convertSRGBToLinear();
      return new THREE.MeshStandardMaterial({color: kapton, metalness: 0, roughness: 0.5,
        transparent: true, opacity: 0.3, depthWrite: false,
        side: THREE.DoubleSide, flatShading: true});
    }
    // flat: wing.glb has no normals, and a plate's faces meet at sharp edges
    return new THREE.MeshStandardMaterial({color: colour, metalness: 0, roughness: 0.75,
                                           side: THREE.DoubleSide, flatShading: true});
  }
  function apply() {
    meshes.forEach(function (m) {
      const k = kinds.get(m.userData.fabgenKind);
      const sel = selected.has(m);
      m.visible = k.on || sel;
      const fade = fading && selected.size && !sel && k.kind !== 'skin';
      m.material = sel ? selected.get(m) : (fade ? faded : k.material);
      m.renderOrder = k.kind === 'skin' || fade ? 1 : 0;
    });
    render();
  }
  function boxOf(list) {
    const b = new THREE.Box3();
    list.forEach(function (m) { b.expandByObject(m); });
    return b;
  }
  let axes = null;  // {up, span, chord}: unit vectors from the model's box
  const modelBox = new THREE.Box3();
  function frame(b, keepDirection) {  // the box just fills the view, seen along a direction
    const c = b.getCenter(new V3());
    const r = Math.max(b.getSize(new V3()).length() / 2, 1e-9);
    let dir = new V3().subVectors(camera.position, controls.target);
    if (!keepDirection || dir.lengthSq() === 0) {
      dir = new V3().addScaledVector(axes.chord, 0.55).addScaledVector(axes.span, -0.9)
        .addScaledVector(axes.up, 0.75);
    }
    dir.normalize();
    const fwd = dir.clone().negate();
    const right = new V3().crossVectors(fwd, camera.up).normalize();
    const up = new V3().crossVectors(right, fwd);
    const tv = Math.tan(camera.fov * Math.PI / 360), th = tv * camera.aspect;
    let dist = 0;
    for (let i = 0; i < 8; i++) {  // every corner inside the frustum, with a margin
      const q = new V3(i & 1 ? b.max.x : b.min.x, i & 2 ? b.max.y : b.min.y,
                       i & 4 ? b.max.z : b.min.z).sub(c);
      const z = q.dot(fwd);
      dist = Math.max(dist, Math.abs(q.dot(right)) / (0.92 * th) - z,
                      Math.abs(q.dot(up)) / (0.92 * tv) - z);
    }
    dist = Math.max(dist, r * 1e-3);
    camera.position.copy(c).addScaledVector(dir, dist);
    camera.near = Math.max(dist - 2 * r, dist / 1000); camera.far = dist + 4 * r;
    camera.updateProjectionMatrix();
    controls.target.copy(c);
    controls.update();
    render();
  }
  function describe(m) {
    info.textContent = '';
    if (!m) { info.textContent = 'click a part to name it'; return; }
    const name = m.userData.fabgenName, known = data.parts[name];
    const k = kinds.get(m.userData.fabgenKind);
    const b = document.createElement('b'); b.textContent = name; info.appendChild(b);
    info.appendChild(document.createTextNode(
      (known && known[0] ? ' · type ' + known[0] : '') + ' · ' + k.one));
    if (known && known[2]) {
      const a = document.createElement('a');
      a.href = '#' + known[2]; a.textContent = 'card';
      info.appendChild(document.createTextNode(' · ')); info.appendChild(a);
    }
  }
  function select(list, frameIt) {  // frameIt: from the page: framed, the rest faded
    selected = new Map(list.map(function (m, i) {
      return [m, highlights[list.length === 2 ? i : 0]];
    }));
    fading = !!frameIt;
    apply();
    if (list.length === 1) describe(list[0]);
    else if (list.length) {
      info.textContent = list.length + ' parts: ';
      list.forEach(function (m, i) {
        if (i) info.appendChild(document.createTextNode(', '));
        if (list.length === 2) {
          const sw = document.createElement('span');
          sw.className = 'sw'; sw.style.background = marks[i];
          info.appendChild(sw);
        }
        info.appendChild(document.createTextNode(m.userData.fabgenName));
      });
    } else describe(null);
    if (frameIt && list.length) frame(focus(list), true);
  }
  function focus(list) {  // two parts that meet (a clash, a crossing): where they meet, closer
    const all = boxOf(list);
    if (list.length !== 2) return all;
    const meet = boxOf([list[0]]).intersect(boxOf([list[1]]));
    if (meet.isEmpty()) return all;
    const least = 0.06 * modelBox.getSize(new V3()).length();
    const c = meet.getCenter(new V3()), size = meet.getSize(new V3());
    const half = new V3(Math.max(size.x, least), Math.max(size.y, least),
                        Math.max(size.z, least)).multiplyScalar(0.5);
    return new THREE.Box3(c.clone().sub(half), c.clone().add(half));
  }
  function byNames(names) {
    const want = new Set();
    names.forEach(function (n) {
      want.add(n);
      Object.keys(data.parts).forEach(function (i) { if (data.parts[i][0] === n) want.add(i); });
    });
    return meshes.filter(function (m) { return want.has(m.userData.fabgenName); });
  }
  const ray = new THREE.Raycaster();
  function pickAt(fx, fy) {
    ray.setFromCamera(new THREE.Vector2(2 * fx - 1, 1 - 2 * fy), camera);
    const hits = ray.intersectObjects(meshes.filter(function (m) { return m.visible; }), false);
    const hit = hits.find(function (h) {  // the skin only where nothing else is hit
      return h.object.userData.fabgenKind !== 'skin';
    }) || hits[0];
    select(hit ? [hit.object] : [], false);
    const name = hit ? hit.object.userData.fabgenName : '';
    const known = data.parts[name];
    console.info('fabgen-viewer: picked ' + (name || 'nothing')
                 + (known ? ' (' + known[0] + ')' : ''));
  }
  function fromHash() {
    let h = '';
    try { h = decodeURIComponent(location.hash.slice(1)); } catch (e) { return; }
    if (h.indexOf('show=') === 0) select(byNames(h.slice(5).split(/[ ,]+/)), true);
    else if (h.indexOf('pick-at=') === 0) {
      const f = h.slice(8).split(',').map(Number);
      if (f.length === 2 && f.every(isFinite)) pickAt(f[0], f[1]);
    }
  }
  function legend() {
    const rows = document.getElementById('legend-rows');
    kinds.forEach(function (k) {
      if (!k.meshes.length) return;
      const label = document.createElement('label');
      const tick = document.createElement('input');
      tick.type = 'checkbox'; tick.checked = k.on; tick.dataset.kind = k.kind;
      tick.addEventListener('change', function () { k.on = tick.checked; apply(); });
      const sw = document.createElement('span');
      sw.className = 'sw'; sw.style.background = '#' + k.swatch;
      if (k.kind === 'skin') sw.style.opacity = '0.6';
      label.appendChild(tick); label.appendChild(sw);
      label.appendChild(document.createTextNode(k.label + ' (' + k.meshes.length + ')'));
      rows.appendChild(label);
    });
  }
  function load(model) {
    scene.add(model);
    model.updateMatrixWorld(true);
    model.traverse(function (o) {
      if (!o.isMesh) return;
      const name = nameOf(o);
      let kind = kindOf(o, name);
      if (!kinds.has(kind)) {  // a kind the GLB names (extras.kind) that the page does not know
        const label = kind.replace(/_/g, ' ');
        kinds.set(kind, {kind: kind, label: label, one: label, re: null, on: true, meshes: []});
      }
      const k = kinds.get(kind);
      if (!k.material) {
        const colour = colourOf(o);
        k.material = materialFor(k, colour);
        k.swatch = (kind === 'skin' ? k.material.color : colour).clone().convertLinearToSRGB()
          .getHexString();
      }
      o.userData.fabgenName = name; o.userData.fabgenKind = kind;
      k.meshes.push(o); meshes.push(o);
    });
    const b = boxOf(meshes.filter(function (m) { return m.userData.fabgenKind !== 'skin'; }));
    if (b.isEmpty()) b.copy(boxOf(meshes));
    modelBox.copy(b);
    const size = b.getSize(new V3());
    const order = [0, 1, 2].sort(function (i, j) {  // thinnest (up), then chord, then span
      return size.getComponent(i) - size.getComponent(j) || i - j;
    });
    const unit = function (i) { return new V3().setComponent(i, 1); };
    axes = {up: unit(order[0]), chord: unit(order[1]), span: unit(order[2])};
    const tip = kinds.get('tip_cap').meshes;  // seen from the root, whichever way the span runs
    const towardTip = tip.length ? boxOf(tip).getCenter(new V3()).sub(b.getCenter(new V3())) : null;
    if (towardTip && towardTip.dot(axes.span) < 0) axes.span.negate();
    camera.up.copy(axes.up);
    controls = new THREE.OrbitControls(camera, renderer.domElement);
    controls.addEventListener('change', render);
    hemi.position.copy(axes.up);
    const c = b.getCenter(new V3()), r = size.length() / 2;
    sun.target.position.copy(c);
    sun.position.copy(c).addScaledVector(axes.up, 3 * r).addScaledVector(axes.chord, r)
      .addScaledVector(axes.span, -2 * r);
    legend();
    apply();
    frame(b, false);
    const on = function (id, what, fn) { document.getElementById(id).addEventListener(what, fn); };
    on('view-reset', 'click', function () { frame(b, false); });
    on('view-clear', 'click', function () { select([], false); });
    on('view-find', 'change', function (e) {
      select(byNames(e.target.value.trim().split(/[ ,]+/)), true);
    });
    let down = null;
    const canvas = renderer.domElement;
    canvas.addEventListener('pointerdown', function (e) { down = [e.clientX, e.clientY]; });
    canvas.addEventListener('pointerup', function (e) {  // a click, not the end of a drag
      const moved = down ? Math.hypot(e.clientX - down[0], e.clientY - down[1]) : Infinity;
      down = null;
      if (moved > 4) return;
      const rect = canvas.getBoundingClientRect();
      pickAt((e.clientX - rect.left) / rect.width, (e.clientY - rect.top) / rect.height);
    });
    document.addEventListener('click', function (e) {
      const t = e.target.closest ? e.target.closest('button.show3d') : null;
      if (!t) return;
      select(byNames(t.dataset.show.split(' ')), true);
      document.getElementById('view').scrollIntoView({block: 'start'});
    });
    window.addEventListener('hashchange', fromHash);
    window.addEventListener('resize', function () {
      renderer.setSize(box.clientWidth, box.clientHeight);
      camera.aspect = box.clientWidth / box.clientHeight;
      camera.updateProjectionMatrix();
      render();
    });
    say('drag to turn, wheel to zoom, right-drag to pan; click a part to name it');
    box.dataset.loaded = 'yes';
    const present = Array.from(kinds.values()).filter(function (k) { return k.meshes.length; });
    console.info('fabgen-viewer: loaded ' + meshes.length + ' meshes of ' + present.length
                 + ' kinds');
    fromHash();
  }
  const raw = atob(window.FABGEN_WING_GLB);
  const bytes = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
  new THREE.GLTFLoader().parse(bytes.buffer, '', function (gltf) { load(gltf.scene); },
    function (err) { say('wing.glb could not be read: ' + (err && err.message || err)); });
})();
"""
