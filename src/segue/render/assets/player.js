/* segue report player: draws the embedded motions on a canvas with orthographic cameras.
 *
 * Data (script#segue-data, written by segue.render.report.player_data): cameras {name: {right, up, toward}},
 * grid segments, and per motion its points (frames x (P*3), world coordinates), bones (parent, child point
 * index pairs), sides (0 trunk, 1 left, 2 right), fps and optional com / support / contacts.
 * A world point p is drawn at (originX + scale * p.right, originY - scale * p.up); the camera is framed once
 * per view so that every frame of every motion fits. window.seguePlayer exposes the state for tests.
 */
(function () {
  "use strict";
  var data = JSON.parse(document.getElementById("segue-data").textContent);
  var canvas = document.getElementById("segue-canvas");
  var context = canvas.getContext("2d");
  var slider = document.getElementById("segue-slider");
  var playButton = document.getElementById("segue-play");
  var frameLabel = document.getElementById("segue-frame");
  var viewSelect = document.getElementById("segue-view");
  var toggles = document.getElementById("segue-toggles");
  var motions = data.motions;
  var clockFps = motions[0].fps;
  var steps = Math.max.apply(null, motions.map(function (m) {
    return Math.floor((m.frames - 1) / m.fps * clockFps + 0.5) + 1;
  }));
  var MARGIN = 24;
  var state = {
    step: 0, playing: false, view: Object.keys(data.cameras)[0], camera: null, drawn: [],
    visible: motions.map(function () { return true; }),
    show: { com: true, support: true, contacts: true },
    startTime: 0, startStep: 0
  };

  function dot(x, y, z, v) { return x * v[0] + y * v[1] + z * v[2]; }

  function frameOf(motion, step) {
    return Math.min(motion.frames - 1, Math.floor(step / clockFps * motion.fps + 0.5 + 1e-9));
  }

  function shade(hex, amount) {
    var rgb = [1, 3, 5].map(function (i) { return parseInt(hex.slice(i, i + 2), 16); });
    var target = amount > 0 ? 255 : 0;
    return "rgb(" + rgb.map(function (c) { return Math.round(c + (target - c) * Math.abs(amount)); }).join(",") + ")";
  }

  function frameCamera() {
    var basis = data.cameras[state.view];
    var x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    motions.forEach(function (motion) {
      motion.points.forEach(function (row) {
        for (var k = 0; k < row.length; k += 3) {
          var x = dot(row[k], row[k + 1], row[k + 2], basis.right);
          var y = dot(row[k], row[k + 1], row[k + 2], basis.up);
          if (x < x0) { x0 = x; } if (x > x1) { x1 = x; }
          if (y < y0) { y0 = y; } if (y > y1) { y1 = y; }
        }
      });
    });
    var scale = Math.min((canvas.width - 2 * MARGIN) / Math.max(x1 - x0, 1e-9),
                         (canvas.height - 2 * MARGIN) / Math.max(y1 - y0, 1e-9));
    state.camera = {
      right: basis.right, up: basis.up, toward: basis.toward, scale: scale,
      originX: canvas.width / 2 - scale * (x0 + x1) / 2,
      originY: canvas.height / 2 + scale * (y0 + y1) / 2,
      width: canvas.width, height: canvas.height
    };
  }

  function toPixel(x, y, z) {
    var c = state.camera;
    return [c.originX + c.scale * dot(x, y, z, c.right), c.originY - c.scale * dot(x, y, z, c.up)];
  }

  function drawGrid() {
    context.strokeStyle = "#d0d0d0";
    context.lineWidth = 1;
    context.beginPath();
    data.grid.forEach(function (segment) {
      var a = toPixel(segment[0][0], segment[0][1], segment[0][2]);
      var b = toPixel(segment[1][0], segment[1][1], segment[1][2]);
      context.moveTo(a[0], a[1]);
      context.lineTo(b[0], b[1]);
    });
    context.stroke();
  }

  function drawDot(p, radius, fill) {
    context.beginPath();
    context.arc(p[0], p[1], radius, 0, 2 * Math.PI);
    context.fillStyle = fill;
    context.fill();
  }

  function groundOf(p) {
    var up = data.up, height = dot(p[0], p[1], p[2], up) - data.floor;
    return [p[0] - height * up[0], p[1] - height * up[1], p[2] - height * up[2]];
  }

  function drawOverlays(motion, frame, pixels) {
    if (state.show.support && motion.support) {
      var polygon = motion.support[frame];
      if (polygon.length) {
        context.beginPath();
        polygon.forEach(function (v, k) {
          var p = toPixel(v[0], v[1], v[2]);
          if (k === 0) { context.moveTo(p[0], p[1]); } else { context.lineTo(p[0], p[1]); }
        });
        context.closePath();
        context.fillStyle = "rgba(44,160,44,0.25)";
        context.strokeStyle = "#2ca02c";
        context.lineWidth = 2;
        context.fill();
        context.stroke();
      }
    }
    if (state.show.contacts && motion.contacts) {
      context.strokeStyle = "#17becf";
      context.lineWidth = 2;
      motion.contacts[frame].forEach(function (point) {
        context.beginPath();
        context.arc(pixels[point][0], pixels[point][1], 8, 0, 2 * Math.PI);
        context.stroke();
      });
    }
    if (state.show.com && motion.com) {
      var com = motion.com[frame], ground = groundOf(com);
      var a = toPixel(com[0], com[1], com[2]), b = toPixel(ground[0], ground[1], ground[2]);
      context.strokeStyle = "#d62728";
      context.setLineDash([5, 4]);
      context.lineWidth = 1;
      context.beginPath();
      context.moveTo(a[0], a[1]);
      context.lineTo(b[0], b[1]);
      context.stroke();
      context.setLineDash([]);
      drawDot(a, 5, "#d62728");
      context.lineWidth = 2;
      context.beginPath();
      context.moveTo(b[0] - 6, b[1] - 6); context.lineTo(b[0] + 6, b[1] + 6);
      context.moveTo(b[0] - 6, b[1] + 6); context.lineTo(b[0] + 6, b[1] - 6);
      context.stroke();
    }
  }

  function drawMotion(motion, index) {
    var frame = frameOf(motion, state.step), row = motion.points[frame];
    var pixels = [], depths = [];
    for (var k = 0; k < row.length; k += 3) {
      pixels.push(toPixel(row[k], row[k + 1], row[k + 2]));
      depths.push(dot(row[k], row[k + 1], row[k + 2], state.camera.toward));
    }
    var colours = [shade(motion.colour, -0.15), shade(motion.colour, -0.5), shade(motion.colour, 0.35)];
    var order = motion.bones.map(function (bone, k) { return k; });
    order.sort(function (a, b) {
      var bonesA = motion.bones[a], bonesB = motion.bones[b];
      return (depths[bonesA[0]] + depths[bonesA[1]]) - (depths[bonesB[0]] + depths[bonesB[1]]);
    });
    context.lineWidth = 3;
    context.lineCap = "round";
    order.forEach(function (k) {
      var bone = motion.bones[k];
      context.strokeStyle = colours[motion.sides[k]];
      context.beginPath();
      context.moveTo(pixels[bone[0]][0], pixels[bone[0]][1]);
      context.lineTo(pixels[bone[1]][0], pixels[bone[1]][1]);
      context.stroke();
    });
    pixels.forEach(function (p) { drawDot(p, 2.5, colours[1]); });
    drawOverlays(motion, frame, pixels);
    state.drawn[index] = pixels;
  }

  function draw() {
    context.fillStyle = "#ffffff";
    context.fillRect(0, 0, canvas.width, canvas.height);
    drawGrid();
    state.drawn = motions.map(function () { return null; });
    motions.forEach(function (motion, index) {
      if (state.visible[index]) { drawMotion(motion, index); }
    });
    slider.value = String(state.step);
    frameLabel.textContent = "frame " + frameOf(motions[0], state.step) + " / " + (motions[0].frames - 1);
    canvas.setAttribute("data-step", String(state.step));
  }

  function setFrame(step) {
    state.step = Math.max(0, Math.min(steps - 1, Math.round(step)));
    draw();
  }

  function tick(now) {
    if (!state.playing) { return; }
    if (!state.startTime) { state.startTime = now; }
    setFrame((state.startStep + Math.floor((now - state.startTime) / 1000 * clockFps)) % steps);
    window.requestAnimationFrame(tick);
  }

  function play() {
    if (state.playing) { return; }
    state.playing = true;
    state.startTime = 0;
    state.startStep = state.step;
    playButton.textContent = "Pause";
    window.requestAnimationFrame(tick);
  }

  function pause() {
    state.playing = false;
    playButton.textContent = "Play";
  }

  function setView(name) {
    if (!data.cameras[name]) { throw new Error("no view " + name); }
    state.view = name;
    viewSelect.value = name;
    frameCamera();
    draw();
  }

  function addToggle(text, checked, onChange) {
    var label = document.createElement("label");
    var box = document.createElement("input");
    box.type = "checkbox";
    box.checked = checked;
    box.addEventListener("change", function () { onChange(box.checked); draw(); });
    label.appendChild(box);
    label.appendChild(document.createTextNode(" " + text));
    toggles.appendChild(label);
  }

  slider.max = String(steps - 1);
  slider.addEventListener("input", function () { pause(); setFrame(Number(slider.value)); });
  playButton.addEventListener("click", function () { if (state.playing) { pause(); } else { play(); } });
  Object.keys(data.cameras).forEach(function (name) {
    var option = document.createElement("option");
    option.value = name;
    option.textContent = name + " view";
    viewSelect.appendChild(option);
  });
  viewSelect.addEventListener("change", function () { setView(viewSelect.value); });
  motions.forEach(function (motion, index) {
    addToggle(motion.name, true, function (on) { state.visible[index] = on; });
  });
  [["com", "COM"], ["support", "support polygon"], ["contacts", "contacts"]].forEach(function (item) {
    var present = motions.some(function (m) { return m[item[0]] !== null; });
    if (present) { addToggle(item[1], true, function (on) { state.show[item[0]] = on; }); }
  });
  document.addEventListener("keydown", function (event) {
    if (event.target.tagName === "INPUT" || event.target.tagName === "SELECT") { return; }
    if (event.key === " ") { event.preventDefault(); if (state.playing) { pause(); } else { play(); } }
    if (event.key === "ArrowRight") { pause(); setFrame(state.step + 1); }
    if (event.key === "ArrowLeft") { pause(); setFrame(state.step - 1); }
  });

  frameCamera();
  draw();
  window.seguePlayer = {
    count: function () { return motions.length; },
    steps: function () { return steps; },
    frame: function () { return state.step; },
    frameOf: function (index) { return frameOf(motions[index], state.step); },
    setFrame: setFrame,
    play: play,
    pause: pause,
    playing: function () { return state.playing; },
    setView: setView,
    camera: function () { return state.camera; },
    drawn: function (index) { return state.drawn[index]; }
  };
}());
