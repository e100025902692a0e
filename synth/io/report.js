// The 3D scene of synth's HTML report: a small WebGL renderer (no library, no network).
// Data: <script id="scene-data">, written by synth/report_html.py; world frame, z up, metres.
// Each robot body is a segment a-b with a radius (capsule), or a point (sphere), per sample.
"use strict";
(function () {
  const data = JSON.parse(document.getElementById("scene-data").textContent);
  const canvas = document.getElementById("scene");
  if (!canvas || !data.robots.length) return;
  const gl = canvas.getContext("webgl", { antialias: true, preserveDrawingBuffer: true });
  if (!gl) {
    document.getElementById("status").textContent = "This browser has no WebGL.";
    return;
  }
  const COLORS = {
    base: [0.45, 0.45, 0.5, 1], joint: [0.95, 0.55, 0.1, 1], link: [0.25, 0.5, 0.85, 1],
    end_effector: [0.2, 0.65, 0.3, 1], obstacle: [0.42, 0.42, 0.48, 0.6],
    start: [0.1, 0.1, 0.1, 1], goal: [0.1, 0.6, 0.25, 1], trace: [0.84, 0.15, 0.16, 1],
    other: [0.45, 0.45, 0.45, 1], closest: [0.9, 0.05, 0.05, 1], grid: [0.8, 0.8, 0.82, 1],
    floor: [0.88, 0.88, 0.84, 1],
  };

  // ---------------------------------------------------------------- small linear algebra
  function mul(a, b) { // column-major 4x4
    const o = new Float32Array(16);
    for (let c = 0; c < 4; c++)
      for (let r = 0; r < 4; r++) {
        let s = 0;
        for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
        o[c * 4 + r] = s;
      }
    return o;
  }
  function perspective(fovy, aspect, near, far) {
    const f = 1 / Math.tan(fovy / 2), o = new Float32Array(16);
    o[0] = f / aspect; o[5] = f; o[10] = (far + near) / (near - far); o[11] = -1;
    o[14] = (2 * far * near) / (near - far);
    return o;
  }
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const unit = (a) => { const n = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / n, a[1] / n, a[2] / n]; };
  function lookAt(eye, target, up) {
    const z = unit(sub(eye, target)), x = unit(cross(up, z)), y = cross(z, x);
    return new Float32Array([x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0,
      -dot(x, eye), -dot(y, eye), -dot(z, eye), 1]);
  }
  // Model matrix of a unit shape stretched along a-b (z axis) with radius r.
  function along(a, b, r) {
    const d = sub(b, a), len = Math.hypot(d[0], d[1], d[2]);
    const z = len > 1e-9 ? [d[0] / len, d[1] / len, d[2] / len] : [0, 0, 1];
    const helper = Math.abs(z[2]) < 0.9 ? [0, 0, 1] : [1, 0, 0];
    const x = unit(cross(helper, z)), y = cross(z, x);
    return new Float32Array([x[0] * r, x[1] * r, x[2] * r, 0, y[0] * r, y[1] * r, y[2] * r, 0,
      z[0] * len, z[1] * len, z[2] * len, 0, a[0], a[1], a[2], 1]);
  }
  const ball = (c, r) => new Float32Array([r, 0, 0, 0, 0, r, 0, 0, 0, 0, r, 0, c[0], c[1], c[2], 1]);

  // ---------------------------------------------------------------- shaders and meshes
  function program(vs, fs) {
    const p = gl.createProgram();
    for (const [type, src] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
      const s = gl.createShader(type);
      gl.shaderSource(s, src); gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      gl.attachShader(p, s);
    }
    gl.linkProgram(p);
    return p;
  }
  const shaded = program(
    "attribute vec3 p; attribute vec3 n; uniform mat4 vp, m; varying vec3 vn;" +
    "void main() { vn = mat3(m) * n; gl_Position = vp * m * vec4(p, 1.0); }",
    "precision mediump float; uniform vec4 color; varying vec3 vn;" +
    "void main() { vec3 l = normalize(vec3(0.4, -0.5, 0.9)); float d = abs(dot(normalize(vn), l));" +
    " gl_FragColor = vec4(color.rgb * (0.35 + 0.65 * d), color.a); }");
  const flat = program(
    "attribute vec3 p; uniform mat4 vp; void main() { gl_Position = vp * vec4(p, 1.0); }",
    "precision mediump float; uniform vec4 color; void main() { gl_FragColor = color; }");

  function mesh(positions, normals, indices) {
    const buffer = (kind, values) => {
      const b = gl.createBuffer(); gl.bindBuffer(kind, b); gl.bufferData(kind, values, gl.STATIC_DRAW); return b;
    };
    return {
      p: buffer(gl.ARRAY_BUFFER, new Float32Array(positions)),
      n: buffer(gl.ARRAY_BUFFER, new Float32Array(normals)),
      i: buffer(gl.ELEMENT_ARRAY_BUFFER, new Uint16Array(indices)), count: indices.length,
    };
  }
  function sphereMesh(rings, sides) {
    const p = [], idx = [];
    for (let i = 0; i <= rings; i++) {
      const v = (Math.PI * i) / rings;
      for (let j = 0; j <= sides; j++) {
        const u = (2 * Math.PI * j) / sides;
        p.push(Math.sin(v) * Math.cos(u), Math.sin(v) * Math.sin(u), Math.cos(v));
      }
    }
    for (let i = 0; i < rings; i++)
      for (let j = 0; j < sides; j++) {
        const a = i * (sides + 1) + j, b = a + sides + 1;
        idx.push(a, b, a + 1, b, b + 1, a + 1);
      }
    return mesh(p, p, idx);
  }
  function cylinderMesh(sides) { // radius 1, z from 0 to 1, open ends (capped by spheres)
    const p = [], n = [], idx = [];
    for (let j = 0; j <= sides; j++) {
      const u = (2 * Math.PI * j) / sides, c = Math.cos(u), s = Math.sin(u);
      p.push(c, s, 0, c, s, 1); n.push(c, s, 0, c, s, 0);
    }
    for (let j = 0; j < sides; j++) idx.push(2 * j, 2 * j + 2, 2 * j + 1, 2 * j + 1, 2 * j + 2, 2 * j + 3);
    return mesh(p, n, idx);
  }
  function boxMesh() { // the cube [-0.5, 0.5]^3, a normal per face
    const p = [], n = [], idx = [];
    for (let axis = 0; axis < 3; axis++)
      for (const sign of [-1, 1]) {
        const u = (axis + 1) % 3, v = (axis + 2) % 3, base = p.length / 3;
        for (const [a, b] of [[-1, -1], [1, -1], [1, 1], [-1, 1]]) {
          const q = [0, 0, 0]; q[axis] = sign / 2; q[u] = a / 2; q[v] = b / 2;
          const m = [0, 0, 0]; m[axis] = sign;
          p.push(...q); n.push(...m);
        }
        idx.push(base, base + 1, base + 2, base, base + 2, base + 3);
      }
    return mesh(p, n, idx);
  }
  const SPHERE = sphereMesh(14, 20), CYLINDER = cylinderMesh(20), BOX = boxMesh();
  const MESHES = { sphere: SPHERE, cylinder: CYLINDER, box: BOX };
  const lineBuffer = gl.createBuffer();

  let viewProj = null;
  function drawMesh(shape, model, color) {
    gl.useProgram(shaded);
    gl.uniformMatrix4fv(gl.getUniformLocation(shaded, "vp"), false, viewProj);
    gl.uniformMatrix4fv(gl.getUniformLocation(shaded, "m"), false, model);
    gl.uniform4fv(gl.getUniformLocation(shaded, "color"), color);
    for (const [name, buffer] of [["p", shape.p], ["n", shape.n]]) {
      const loc = gl.getAttribLocation(shaded, name);
      gl.bindBuffer(gl.ARRAY_BUFFER, buffer); gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, 3, gl.FLOAT, false, 0, 0);
    }
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, shape.i);
    gl.drawElements(gl.TRIANGLES, shape.count, gl.UNSIGNED_SHORT, 0);
  }
  function drawLines(points, color, mode) {
    gl.useProgram(flat);
    gl.uniformMatrix4fv(gl.getUniformLocation(flat, "vp"), false, viewProj);
    gl.uniform4fv(gl.getUniformLocation(flat, "color"), color);
    const loc = gl.getAttribLocation(flat, "p");
    gl.bindBuffer(gl.ARRAY_BUFFER, lineBuffer);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(points), gl.DYNAMIC_DRAW);
    gl.enableVertexAttribArray(loc); gl.vertexAttribPointer(loc, 3, gl.FLOAT, false, 0, 0);
    gl.drawArrays(mode, 0, points.length / 3);
  }

  // ---------------------------------------------------------------- camera
  const w = data.world, lo = w.lower, hi = w.upper;
  const centre = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
  const size = Math.max(Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]), 1.0);
  const camera = { azimuth: -0.9, elevation: 0.55, distance: 1.7 * size };
  let drag = null;
  canvas.addEventListener("mousedown", (e) => { drag = [e.clientX, e.clientY]; });
  window.addEventListener("mouseup", () => { drag = null; });
  window.addEventListener("mousemove", (e) => {
    if (!drag) return;
    camera.azimuth -= (e.clientX - drag[0]) * 0.01;
    camera.elevation = Math.max(-1.5, Math.min(1.5, camera.elevation + (e.clientY - drag[1]) * 0.01));
    drag = [e.clientX, e.clientY]; draw();
  });
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault(); camera.distance *= Math.exp(e.deltaY * 0.001); draw();
  }, { passive: false });

  // ---------------------------------------------------------------- scene
  const select = document.getElementById("robot"), slider = document.getElementById("time");
  const clock = document.getElementById("clock"), status = document.getElementById("status");
  const play = document.getElementById("play");
  data.robots.forEach((r, i) => {
    const o = document.createElement("option");
    o.value = i; o.textContent = (r.rank ? r.rank + ". " : "") + r.name; select.appendChild(o);
  });
  let robot = data.robots[0], frame = 0, playing = false, last = 0;
  function tube(points, radius) { // model matrices of thin cylinders along a polyline
    const out = [];
    for (let k = 0; k + 5 < points.length; k += 3)
      out.push(along(points.slice(k, k + 3), points.slice(k + 3, k + 6), radius));
    return out;
  }
  function choose(i) {
    robot = data.robots[i]; frame = 0;
    if (!robot.tube) robot.tube = tube(robot.tcp, 0.01);
    slider.max = robot.times.length - 1; slider.value = 0; draw();
  }
  select.addEventListener("change", () => choose(+select.value));
  slider.addEventListener("input", () => { frame = +slider.value; draw(); });
  play.addEventListener("click", () => {
    playing = !playing; play.textContent = playing ? "pause" : "play";
    if (playing) { if (frame >= robot.times.length - 1) frame = 0; last = performance.now(); requestAnimationFrame(tick); }
  });
  function tick(now) {
    if (!playing) return;
    const step = Math.floor(((now - last) / 4000) * robot.times.length);
    if (step > 0) {
      last = now; frame = Math.min(frame + step, robot.times.length - 1); slider.value = frame; draw();
      if (frame >= robot.times.length - 1) { playing = false; play.textContent = "play"; return; }
    }
    requestAnimationFrame(tick);
  }
  const point = (flatArray, k) => [flatArray[3 * k], flatArray[3 * k + 1], flatArray[3 * k + 2]];

  function grid() {
    const lines = [], z = w.floor === null ? 0 : w.floor, half = Math.ceil(size), step = 0.25;
    for (let x = -half; x <= half + 1e-9; x += step) {
      lines.push(x, -half, z, x, half, z, -half, x, z, half, x, z);
    }
    return lines;
  }
  const GRID = grid();

  function draw() {
    const dpr = 1;
    gl.viewport(0, 0, canvas.width * dpr, canvas.height * dpr);
    gl.clearColor(0.957, 0.961, 0.969, 1); gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    const c = camera, ce = Math.cos(c.elevation);
    const eye = [centre[0] + c.distance * ce * Math.cos(c.azimuth), centre[1] + c.distance * ce * Math.sin(c.azimuth),
      centre[2] + c.distance * Math.sin(c.elevation)];
    viewProj = mul(perspective(0.7, canvas.width / canvas.height, 0.05, 100), lookAt(eye, centre, [0, 0, 1]));
    if (w.floor !== null) drawMesh(CYLINDER, new Float32Array([size * 1.5, 0, 0, 0, 0, size * 1.5, 0, 0, 0, 0, 0.001, 0, 0, 0, w.floor - 0.001, 1]), COLORS.floor);
    drawLines(GRID, COLORS.grid, gl.LINES);
    // the robot at this sample
    const nb = robot.bodies.length, s = robot.segments, base = frame * nb * 6;
    robot.bodies.forEach((b, i) => {
      const o = base + i * 6, a = [s[o], s[o + 1], s[o + 2]], e = [s[o + 3], s[o + 4], s[o + 5]];
      const color = COLORS[b.kind] || COLORS.link;
      drawMesh(SPHERE, ball(a, b.radius), color);
      if (b.shape === "capsule") { drawMesh(SPHERE, ball(e, b.radius), color); drawMesh(CYLINDER, along(a, e, b.radius), color); }
    });
    for (const t of w.targets) {
      drawMesh(SPHERE, ball(t.position, 0.03), COLORS[t.name.split(" ")[0]] || COLORS.start);
      if (t.rotation) {
        const R = t.rotation, p = t.position;
        for (let k = 0; k < 3; k++) {
          const tip = [p[0] + 0.2 * R[k], p[1] + 0.2 * R[3 + k], p[2] + 0.2 * R[6 + k]];
          drawLines([...p, ...tip], [k === 0 ? 0.9 : 0, k === 1 ? 0.7 : 0, k === 2 ? 0.9 : 0, 1], gl.LINES);
        }
      }
    }
    for (const m of robot.tube) drawMesh(CYLINDER, m, COLORS.trace);
    for (const other of Object.values(robot.others)) drawLines(other, COLORS.other, gl.LINE_STRIP);
    const d = robot.clearance[frame];
    if (d !== null) {
      const q = robot.closest.slice(frame * 6, frame * 6 + 6);
      drawMesh(CYLINDER, along(q.slice(0, 3), q.slice(3, 6), 0.008), COLORS.closest);
      gl.disable(gl.DEPTH_TEST); drawLines(q, COLORS.closest, gl.LINES); gl.enable(gl.DEPTH_TEST);
    }
    // obstacles last, translucent
    gl.enable(gl.BLEND); gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA); gl.depthMask(false);
    for (const o of w.obstacles)
      for (const part of o.parts) drawMesh(MESHES[part.mesh], new Float32Array(part.m), COLORS.obstacle);
    gl.depthMask(true); gl.disable(gl.BLEND);
    const pair = robot.pair[frame] >= 0 ? robot.pairs[robot.pair[frame]].join(" / ") : "";
    clock.textContent = "t = " + robot.times[frame].toFixed(3);
    status.textContent = robot.name + " (" + robot.planner + "): " +
      (d === null ? "no collision pairs" : "closest pair " + pair + ", " + d.toFixed(3) + " m");
    canvas.dataset.frame = frame;
  }
  choose(0);
  window.synthReady = true;
})();
