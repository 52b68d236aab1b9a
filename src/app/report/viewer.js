// report.html's 3D view of the final world model: brep::triangulate's triangles, flat-shaded,
// coloured by the last view's class or by owner. Drag to orbit, wheel to zoom. WebGL 1, no library, so
// the page works from file:// with no network. Marks <html data-viewer="..."> when it has run to the end.
(function () {
  'use strict';
  // The overlay's set colours (src/change/overlay.cpp), so the two pictures read alike.
  var CLASS_RGB = { validated: [26, 217, 51], added: [38, 89, 255], removed: [255, 38, 26],
                    occluded: [115, 115, 115], 'not decided': [204, 204, 204] };

  function ownerRgb(owner) {
    if (owner === 'table') return [222, 205, 170];
    if (owner === '?') return [150, 150, 150];
    var h = 0;
    for (var i = 0; i < owner.length; ++i) h = (h * 31 + owner.charCodeAt(i)) >>> 0;
    var hue = (h % 360) / 60, x = 1 - Math.abs(hue % 2 - 1), rgb = [[1, x, 0], [x, 1, 0], [0, 1, x], [0, x, 1], [x, 0, 1], [1, 0, x]][Math.floor(hue)];
    return rgb.map(function (c) { return Math.round(60 + 170 * c); });
  }

  function perspective(fovy, aspect, near, far) {
    var f = 1 / Math.tan(fovy / 2), d = near - far;
    return [f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / d, -1, 0, 0, 2 * far * near / d, 0];
  }
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function unit(a) { var n = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / n, a[1] / n, a[2] / n]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  // Column-major view matrix of a camera at `eye` looking at `target`, world z up.
  function lookAt(eye, target) {
    var z = unit(sub(eye, target)), x = unit(cross([0, 0, 1], z)), y = cross(z, x);
    return [x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0, -dot(x, eye), -dot(y, eye), -dot(z, eye), 1];
  }
  function multiply(a, b) {
    var m = new Array(16);
    for (var c = 0; c < 4; ++c) for (var r = 0; r < 4; ++r) {
      var s = 0;
      for (var k = 0; k < 4; ++k) s += a[k * 4 + r] * b[c * 4 + k];
      m[c * 4 + r] = s;
    }
    return m;
  }

  var VS = 'attribute vec3 p; attribute vec3 n; attribute vec3 c; uniform mat4 mvp; varying vec3 col;' +
           'void main() { float l = 0.35 + 0.65 * abs(dot(normalize(n), normalize(vec3(0.4, -0.5, 0.8))));' +
           '  col = c * l; gl_Position = mvp * vec4(p, 1.0); }';
  var FS = 'precision mediump float; varying vec3 col; void main() { gl_FragColor = vec4(col, 1.0); }';

  function program(gl) {
    var prog = gl.createProgram();
    [[gl.VERTEX_SHADER, VS], [gl.FRAGMENT_SHADER, FS]].forEach(function (s) {
      var sh = gl.createShader(s[0]);
      gl.shaderSource(sh, s[1]);
      gl.compileShader(sh);
      gl.attachShader(prog, sh);
    });
    gl.linkProgram(prog);
    return prog;
  }

  function buffer(gl, prog, name, data) {
    var b = gl.createBuffer(), loc = gl.getAttribLocation(prog, name);
    gl.bindBuffer(gl.ARRAY_BUFFER, b);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(data), gl.STATIC_DRAW);
    gl.enableVertexAttribArray(loc);
    gl.vertexAttribPointer(loc, 3, gl.FLOAT, false, 0, 0);
    return b;
  }

  function setup(div) {
    var mesh = JSON.parse(document.getElementById(div.getAttribute('data-mesh')).textContent);
    var canvas = div.querySelector('canvas'), status = div.querySelector('.status');
    var gl = canvas.getContext('webgl');
    if (!gl) { status.textContent = 'WebGL is not available in this browser; the tables list the same faces.'; return 'no-webgl'; }
    // Flat shading: three vertices of their own per triangle, each with the triangle's normal.
    var P = mesh.positions, T = mesh.triangles, pos = [], nrm = [], lo = [1e9, 1e9, 1e9], hi = [-1e9, -1e9, -1e9];
    for (var t = 0; t < T.length; t += 3) {
      var v = [0, 1, 2].map(function (k) { return [P[3 * T[t + k]], P[3 * T[t + k] + 1], P[3 * T[t + k] + 2]]; });
      var n = cross(sub(v[1], v[0]), sub(v[2], v[0]));
      v.forEach(function (q) {
        pos.push(q[0], q[1], q[2]); nrm.push(n[0], n[1], n[2]);
        for (var a = 0; a < 3; ++a) { lo[a] = Math.min(lo[a], q[a]); hi[a] = Math.max(hi[a], q[a]); }
      });
    }
    var prog = program(gl);
    gl.useProgram(prog);
    buffer(gl, prog, 'p', pos);
    buffer(gl, prog, 'n', nrm);
    var colours = null, mvp = gl.getUniformLocation(prog, 'mvp');
    var centre = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
    var radius = Math.max(0.05, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2);
    var orbit = { az: -1.9, el: 0.75, dist: 1.9 * radius };

    function colour(mode) {
      var rgb = [], seen = {};
      for (var t = 0; t < T.length / 3; ++t) {
        var face = mesh.faces[mesh.triangle_face[t]], key = mode === 'owner' ? face.owner : face['class'];
        var c = mode === 'owner' ? ownerRgb(key) : CLASS_RGB[key];
        seen[key] = c;
        for (var k = 0; k < 3; ++k) rgb.push(c[0] / 255, c[1] / 255, c[2] / 255);
      }
      if (colours) gl.deleteBuffer(colours);
      colours = buffer(gl, prog, 'c', rgb);
      var legend = div.querySelector('.legend');
      legend.textContent = '';
      Object.keys(seen).sort().forEach(function (key) {
        var chip = document.createElement('span');
        chip.className = 'chip';
        chip.style.background = 'rgb(' + seen[key].join(',') + ')';
        legend.appendChild(chip);
        legend.appendChild(document.createTextNode(key + '   '));
      });
    }
    function draw() {
      var eye = [centre[0] + orbit.dist * Math.cos(orbit.el) * Math.cos(orbit.az),
                 centre[1] + orbit.dist * Math.cos(orbit.el) * Math.sin(orbit.az), centre[2] + orbit.dist * Math.sin(orbit.el)];
      var m = multiply(perspective(0.8, canvas.width / canvas.height, orbit.dist / 50, orbit.dist * 4), lookAt(eye, centre));
      gl.viewport(0, 0, canvas.width, canvas.height);
      gl.clearColor(0.125, 0.14, 0.165, 1);
      gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
      gl.enable(gl.DEPTH_TEST);
      gl.uniformMatrix4fv(mvp, false, m);
      gl.drawArrays(gl.TRIANGLES, 0, pos.length / 3);
    }

    var drag = null;
    canvas.addEventListener('mousedown', function (e) { drag = [e.clientX, e.clientY]; });
    window.addEventListener('mouseup', function () { drag = null; });
    window.addEventListener('mousemove', function (e) {
      if (!drag) return;
      orbit.az -= (e.clientX - drag[0]) * 0.01;
      orbit.el = Math.max(-1.5, Math.min(1.5, orbit.el + (e.clientY - drag[1]) * 0.01));
      drag = [e.clientX, e.clientY];
      draw();
    });
    canvas.addEventListener('wheel', function (e) {
      e.preventDefault();
      orbit.dist = Math.max(radius * 0.3, orbit.dist * (e.deltaY > 0 ? 1.1 : 1 / 1.1));
      draw();
    }, { passive: false });
    var select = div.querySelector('select');
    select.addEventListener('change', function () { colour(select.value); draw(); });
    colour(select.value);
    draw();
    status.textContent = (T.length / 3) + ' triangles of ' + mesh.faces.length + ' faces; drag to orbit, wheel to zoom.';
    return 'webgl';
  }

  var states = [];
  document.querySelectorAll('.viewer').forEach(function (div) { states.push(setup(div)); });
  document.documentElement.setAttribute('data-viewer', states.length ? states.join(' ') : 'none');
})();
