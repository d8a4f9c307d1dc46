/* psmc-cosim interactive plots (psmc_cosim/interactive.py): every .psmc-plot drawn with uPlot from
 * its JSON data; the data of the view are picked anew at each zoom (full-rate windows inside, the
 * exact min/max envelope outside), so the page holds every step of a window and never more points
 * than about two per pixel column. Marks each plot data-ready="true" once drawn. */
(function () {
  "use strict";
  var COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];

  function bytes(b64) {
    var s = atob(b64), u = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return u.buffer;
  }
  function f32(b64) { return new Float32Array(bytes(b64)); }
  function f64(b64) { return new Float64Array(bytes(b64)); }

  function decode(d) {
    var s = { label: d.label, points: d.points, exact: d.exact, windows: [] };
    if (d.x) { s.x = f64(d.x); s.y = f32(d.y); }
    if (d.env) s.env = { t0: d.env.t0, dt: d.env.dt, lo: f32(d.env.lo), hi: f32(d.env.hi) };
    d.windows.forEach(function (w) {
      var v = f32(w.v);
      s.windows.push({ t0: w.t0, h: w.h, v: v, t1: w.t0 + (v.length - 1) * w.h, label: w.label });
    });
    return s;
  }

  function num(v) { return isFinite(v) ? v : null; }

  /* Tick labels with as many decimals as the tick spacing needs (exponents for tiny or huge values). */
  function ticks(log) {
    return function (u, splits, ax, space, incr) {
      if (log) return splits.map(function (v) { return v == null ? "" : String(Number(v.toPrecision(3))); });
      var big = Math.max.apply(null, splits.map(function (v) { return Math.abs(v || 0); })) || 1;
      var dec = Math.max(0, Math.ceil(-Math.log10(incr) - 1e-9));
      if (big >= 1e6 || (big < 1e-3 && dec > 4)) {
        var digits = Math.max(1, Math.ceil(Math.log10(big / incr) - 1e-9));
        return splits.map(function (v) { return v == null ? "" : v.toExponential(Math.min(digits, 8)); });
      }
      return splits.map(function (v) { return v == null ? "" : v.toFixed(Math.min(dec, 12)); });
    };
  }

  /* xs, ys folded to at most `cols` columns of [a, b]: per column its min and max, in x order. */
  function foldPoints(xs, ys, a, b, cols) {
    var ox = [], oy = [], w = (b - a) / cols, i = 0, n = xs.length;
    while (i < n) {
      var c = Math.floor((xs[i] - a) / w), lo = i, hi = i, j = i;
      while (j < n && Math.floor((xs[j] - a) / w) === c) {
        if (ys[j] < ys[lo]) lo = j;
        if (ys[j] > ys[hi]) hi = j;
        j++;
      }
      var first = Math.min(lo, hi), second = Math.max(lo, hi);
      ox.push(xs[first]); oy.push(num(ys[first]));
      if (second !== first) { ox.push(xs[second]); oy.push(num(ys[second])); }
      i = j;
    }
    return [ox, oy];
  }

  /* The points of series s to draw for the view [a, b] with `cols` pixel columns. */
  function pick(s, a, b, cols) {
    var xs = [], ys = [], i;
    var eps = 1e-9 * Math.max(1e-300, Math.abs(b - a));
    for (var k = 0; k < s.windows.length; k++) {
      var w = s.windows[k];
      if (a >= w.t0 - eps && b <= w.t1 + eps) {   /* the view lies inside a full-rate window */
        var i0 = Math.max(0, Math.ceil((a - w.t0) / w.h - 1e-6)), i1 = Math.min(w.v.length - 1, Math.floor((b - w.t0) / w.h + 1e-6));
        for (i = i0; i <= i1; i++) { xs.push(w.t0 + i * w.h); ys.push(w.v[i]); }
        return xs.length > 2 * cols ? foldPoints(xs, ys, a, b, cols) : [xs, ys.map(num)];
      }
    }
    if (s.x) {
      for (i = 0; i < s.x.length; i++) if (s.x[i] >= a - eps && s.x[i] <= b + eps) { xs.push(s.x[i]); ys.push(s.y[i]); }
      return xs.length > 2 * cols ? foldPoints(xs, ys, a, b, cols) : [xs, ys.map(num)];
    }
    if (s.env) {
      var e = s.env, n = e.lo.length;
      var c0 = Math.max(0, Math.floor((a - e.t0) / e.dt) - 1), c1 = Math.min(n - 1, Math.ceil((b - e.t0) / e.dt));
      var per = Math.max(1, Math.ceil((c1 - c0 + 1) / cols));
      for (var c = c0; c <= c1; c += per) {
        var lo = Infinity, hi = -Infinity;
        for (var j = c; j < Math.min(n, c + per); j++) { lo = Math.min(lo, e.lo[j]); hi = Math.max(hi, e.hi[j]); }
        var t = e.t0 + (c + per / 2) * e.dt, up = ((c - c0) / per) % 2 === 0;
        xs.push(t, t); ys.push(num(up ? lo : hi), num(up ? hi : lo));
      }
    }
    return [xs, ys];
  }

  /* One uPlot data table (a shared, sorted x; null where a series has no point) of the picks. */
  function table(picks) {
    var rows = [];
    picks.forEach(function (p, k) { for (var i = 0; i < p[0].length; i++) rows.push([p[0][i], k, p[1][i], rows.length]); });
    rows.sort(function (r, q) { return r[0] - q[0] || r[3] - q[3]; });
    var data = [rows.map(function (r) { return r[0]; })];
    picks.forEach(function (p, k) {
      data.push(rows.map(function (r) { return r[1] === k ? r[2] : null; }));
    });
    return data;
  }

  function yRange(u, data, logy) {
    var lo = Infinity, hi = -Infinity;
    for (var k = 1; k < data.length; k++) {
      if (!u.series[k].show) continue;
      var col = data[k];
      for (var i = 0; i < col.length; i++) {
        var v = col[i];
        if (v === null || (logy && v <= 0)) continue;
        if (v < lo) lo = v;
        if (v > hi) hi = v;
      }
    }
    if (!isFinite(lo)) return logy ? [1e-3, 1] : [-1, 1];
    if (logy) return [lo / 1.3, hi * 1.3];
    var pad = (hi - lo) * 0.05 || Math.abs(hi) * 0.05 || 1e-12;
    return [lo - pad, hi + pad];
  }

  function make(el, d) {
    var series = d.series.map(decode), busy = false, u;
    var cols = Math.max(200, Math.round(el.clientWidth || 900));

    /* Show [a, b]: the data of the view, the x and y scales. */
    function view(a, b) {
      a = Math.max(d.xmin, a); b = Math.min(d.xmax, b);
      if (!(b > a)) return;
      var data = table(series.map(function (s) { return pick(s, a, b, cols); }));
      var yr = yRange(u, data, d.logy);
      busy = true;
      u.batch(function () {
        u.setData(data, false);
        u.setScale("x", { min: a, max: b });
        u.setScale("y", { min: yr[0], max: yr[1] });
      });
      busy = false;
    }

    var opts = {
      title: d.title, width: cols, height: 300,
      scales: { x: { time: false, auto: false, distr: d.logx ? 3 : 1 }, y: { auto: false, distr: d.logy ? 3 : 1 } },
      series: [{ label: d.xlabel, value: function (u, v) { return v == null ? "-" : v.toPrecision(7); } }].concat(series.map(function (s, k) {
        var o = { label: s.label, stroke: COLORS[k % COLORS.length], width: 1, spanGaps: true,
                  value: function (u, v) { return v == null ? "-" : v.toPrecision(5); } };
        if (s.points) { o.paths = function () { return null; }; o.points = { show: true, size: 5, fill: COLORS[k % COLORS.length] }; }
        else o.points = { show: !!s.x && s.x.length <= 60, size: 5 };   /* a few explicit points: marked */
        return o;
      })),
      axes: [{ label: d.xlabel, values: ticks(d.logx) }, { label: d.ylabel, size: 80, values: ticks(d.logy) }],
      cursor: { drag: { x: true, y: false, setScale: true }, bind: { dblclick: function () { return null; } } },
      hooks: {
        setScale: [function (u, key) { if (key === "x" && !busy) view(u.scales.x.min, u.scales.x.max); }],
        setSeries: [function () { view(u.scales.x.min, u.scales.x.max); }],
        draw: [function (u) {
          var ctx = u.ctx, top = u.bbox.top, h = u.bbox.height;
          ctx.save();
          ctx.fillStyle = "rgba(255, 170, 0, 0.12)";
          d.marks.forEach(function (m) {
            var x0 = u.valToPos(m.t0, "x", true), x1 = u.valToPos(m.t1, "x", true);
            x0 = Math.max(x0, u.bbox.left); x1 = Math.min(x1, u.bbox.left + u.bbox.width);
            if (x1 > x0) ctx.fillRect(x0, top, Math.max(1, x1 - x0), h);
          });
          ctx.restore();
          if (el.dataset.ready !== "true") el.dataset.ready = "true";
        }]
      }
    };
    var data0 = table(series.map(function (s) { return pick(s, d.xmin, d.xmax, cols); }));
    u = new uPlot(opts, data0, el);
    view(d.xmin, d.xmax);

    u.over.addEventListener("dblclick", function () { view(d.xmin, d.xmax); });
    u.over.addEventListener("wheel", function (ev) {
      ev.preventDefault();
      var a = u.scales.x.min, b = u.scales.x.max, w = b - a;
      if (ev.shiftKey || Math.abs(ev.deltaX) > Math.abs(ev.deltaY)) {
        var dx = (ev.shiftKey ? ev.deltaY : ev.deltaX) > 0 ? 0.1 * w : -0.1 * w;
        dx = Math.max(d.xmin - a, Math.min(d.xmax - b, dx));
        view(a + dx, b + dx);
      } else {
        var at = u.posToVal(ev.offsetX, "x"), f = ev.deltaY > 0 ? 1.25 : 0.8;
        view(at - (at - a) * f, at + (b - at) * f);
      }
    }, { passive: false });
    /* shift-drag pans */
    var pan = null;
    u.over.addEventListener("mousedown", function (ev) {
      if (!ev.shiftKey) return;
      ev.stopPropagation(); ev.preventDefault();
      pan = { x: ev.clientX, a: u.scales.x.min, b: u.scales.x.max };
    }, true);
    window.addEventListener("mousemove", function (ev) {
      if (!pan) return;
      var w = pan.b - pan.a, dx = -(ev.clientX - pan.x) / u.bbox.width * w * (window.devicePixelRatio || 1);
      dx = Math.max(d.xmin - pan.a, Math.min(d.xmax - pan.b, dx));
      view(pan.a + dx, pan.b + dx);
    });
    window.addEventListener("mouseup", function () { pan = null; });

    var bar = document.createElement("div");
    bar.className = "psmc-zoom";
    function button(text, a, b) {
      var btn = document.createElement("button");
      btn.type = "button"; btn.textContent = text;
      btn.addEventListener("click", function () { view(a, b); });
      bar.appendChild(btn);
    }
    button(d.marks.length ? "whole run" : "whole range", d.xmin, d.xmax);
    d.marks.forEach(function (m) { button(m.label || (m.t0.toPrecision(4) + " s"), m.t0, m.t1); });
    var hint = document.createElement("span");
    hint.className = "psmc-hint";
    hint.textContent = d.marks.length ? "drag: zoom, shift-drag or shift-wheel: pan, wheel: zoom, double-click: reset; shaded: every step recorded"
                                      : "drag: zoom, shift-drag or shift-wheel: pan, wheel: zoom, double-click: reset";
    bar.appendChild(hint);
    el.appendChild(bar);

    window.addEventListener("resize", function () {
      var w = Math.max(200, Math.round(el.clientWidth || 900));
      if (w !== cols) { cols = w; u.setSize({ width: w, height: 300 }); view(u.scales.x.min, u.scales.x.max); }
    });

    /* for a reader's console and the browser tests */
    el.psmc = {
      uplot: u, view: view, marks: d.marks, series: series, xmin: d.xmin, xmax: d.xmax, labels: series.map(function (s) { return s.label; }),
      count: function (k) {
        var xs = u.data[0], ys = u.data[k + 1], a = u.scales.x.min, b = u.scales.x.max, n = 0;
        for (var i = 0; i < xs.length; i++) if (ys[i] !== null && xs[i] >= a && xs[i] <= b) n++;
        return n;
      }
    };
  }

  function init() {
    document.documentElement.classList.add("psmc-js");
    var nodes = document.querySelectorAll("script.psmc-plot-data");
    for (var i = 0; i < nodes.length; i++) {
      var el = document.getElementById(nodes[i].getAttribute("data-for"));
      try {
        make(el, JSON.parse(nodes[i].textContent));
      } catch (err) {
        el.dataset.ready = "error";
        el.closest(".psmc-figure").classList.add("psmc-failed");
        el.textContent = "this plot could not be drawn: " + err;
        console.error(err);
      }
    }
  }
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", init);
  else init();
})();
