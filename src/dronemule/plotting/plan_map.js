/* dronemule plan map: draws the data of dronemule.plotting.html.map_data with Leaflet.
 * Used by plan.html (inlined) and by `dronemule serve` (served). Every string from the input
 * is put on the page with textContent, never as markup. */
(function (global) {
  'use strict';

  var COLOURS = ['#1f63b4', '#d6452a', '#23995a', '#8a4fc7', '#e08a00', '#8c564b',
                 '#d1439b', '#4d4d4d'];

  function el(tag, cls, text) {
    var e = document.createElement(tag);
    if (cls) { e.className = cls; }
    if (text !== undefined && text !== null) { e.textContent = String(text); }
    return e;
  }

  function fmt(v, digits) {
    if (v === null || v === undefined || !isFinite(v)) { return '-'; }
    return Number(v).toLocaleString('en-US', {maximumFractionDigits: digits === undefined ? 1 : digits});
  }

  function fmtM(m) { return m >= 1000 ? fmt(m / 1000, 3) + ' km' : fmt(m, 1) + ' m'; }

  function fmtBits(b) {
    if (b === null || b === undefined) { return null; }
    var s = fmt(b, 0) + ' bit';
    if (b >= 8000) { s += ' (' + fmt(b / 8000, 1) + ' kB)'; }
    return s;
  }

  /* a tooltip: a title line and label/value rows, all as text */
  function tip(title, rows) {
    var box = el('div', 'dm-tip');
    box.appendChild(el('div', 'dm-tip-title', title));
    rows.forEach(function (r) {
      if (r[1] === null || r[1] === undefined || r[1] === '') { return; }
      var row = el('div', 'dm-tip-row');
      row.appendChild(el('span', 'dm-tip-k', r[0]));
      row.appendChild(el('span', 'dm-tip-v', r[1]));
      box.appendChild(row);
    });
    return box;
  }

  function colourOf(uavs, uav) {
    var i = uavs.indexOf(uav);
    return COLOURS[(i < 0 ? 0 : i) % COLOURS.length];
  }

  function servedText(s, data) {
    var w = s.waypoint;
    if (!w) { return s.served ? 'yes' : 'not served'; }
    var name = w.role === 'waypoint' ? 'waypoint ' + w.seq : w.role;
    return data.tracks.length > 1 ? name + ' (' + w.label + ')' : name;
  }

  function windowText(w) {
    if (!w || w.t_start_s === null || w.t_end_s === null) { return null; }
    var s = fmt(w.t_start_s, 1) + ' s to ' + fmt(w.t_end_s, 1) + ' s';
    if (w.channel !== null && w.channel !== undefined) { s += ', channel ' + w.channel; }
    return s;
  }

  /* the no-fly areas and the fence of data.airspace (absent or null: none), as
     {kind: 'nofly' | 'fence', area: {name, points}} */
  function airspaceAreas(data) {
    var air = data.airspace;
    if (!air) { return []; }
    var out = (air.no_fly || []).map(function (a) { return {kind: 'nofly', area: a}; });
    if (air.fence) { out.push({kind: 'fence', area: air.fence}); }
    return out;
  }

  function boundsOf(data) {
    var pts = [];
    var metric = !data.geographic;
    data.sensors.forEach(function (s) {
      var r = s.radius_m || 0;
      var dlat = metric ? r : r / 111320;
      var dlng = metric ? r : r / (111320 * Math.max(Math.cos(s.pos[0] * Math.PI / 180), 0.01));
      pts.push([s.pos[0] - dlat, s.pos[1] - dlng], [s.pos[0] + dlat, s.pos[1] + dlng]);
    });
    data.tracks.forEach(function (t) { t.points.forEach(function (p) { pts.push(p); }); });
    airspaceAreas(data).forEach(function (a) {
      a.area.points.forEach(function (p) { pts.push(p); });
    });
    return pts.length ? L.latLngBounds(pts) : null;
  }

  /* ---------------------------------------------------------------- terrain profile */
  var SVG_NS = 'http://www.w3.org/2000/svg';

  function svgEl(tag, attrs, text) {
    var e = document.createElementNS(SVG_NS, tag);
    Object.keys(attrs || {}).forEach(function (k) { e.setAttribute(k, String(attrs[k])); });
    if (text !== undefined && text !== null) { e.textContent = String(text); }
    return e;
  }

  /* about n round tick values covering [lo, hi] */
  function ticks(lo, hi, n) {
    var span = hi - lo;
    if (!(span > 0)) { return [lo]; }
    var raw = span / n, e = Math.pow(10, Math.floor(Math.log10(raw))), step = 10 * e;
    [1, 2, 5, 10].some(function (m) { if (m * e >= raw) { step = m * e; return true; } return false; });
    var out = [];
    for (var v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) { out.push(v); }
    return out;
  }

  /* the flights of terrain.profiles one after the other: [{p, off}], the total length, and
     the least clearance over the points at each flight's altitude (not its climb or descent) */
  function profileLayout(terrain) {
    var profs = terrain.profiles, total = 0;
    profs.forEach(function (p) { total += p.s_m[p.s_m.length - 1]; });
    var gap = profs.length > 1 ? 0.015 * total : 0, off = 0, least = null;
    var lo = Infinity, hi = -Infinity, need = terrain.min_clearance_m;
    var out = profs.map(function (p) {
      var top = -Infinity;   /* a loop: Math.max.apply overflows the stack on long arrays */
      p.alt_amsl_m.forEach(function (a) { if (a > top) { top = a; } });
      p.s_m.forEach(function (s, i) {
        var g = p.ground_amsl_m[i], a = p.alt_amsl_m[i];
        lo = Math.min(lo, g);
        hi = Math.max(hi, a, g + (need || 0));
        if (a >= top - 1e-3 && (least === null || a - g < least.c)) {
          least = {c: a - g, x: off + s, a: a, g: g};
        }
      });
      var item = {p: p, off: off};
      off += p.s_m[p.s_m.length - 1] + gap;
      return item;
    });
    return {items: out, length: Math.max(off - gap, 1e-9), lo: lo, hi: hi, least: least};
  }

  /* draw the terrain profile chart into host (emptied first); returns {redraw} */
  function drawProfile(host, terrain) {
    host.classList.add('dm-profile');
    function render() {
      while (host.firstChild) { host.removeChild(host.firstChild); }
      var lay = profileLayout(terrain);
      var least = terrain.least_clearance_m !== null && terrain.least_clearance_m !== undefined ?
        terrain.least_clearance_m : (lay.least ? lay.least.c : null);
      var head = el('div', 'dm-profile-head');
      head.appendChild(el('span', 'dm-profile-title', 'Terrain profile'));
      if (terrain.dem) { head.appendChild(el('span', 'dm-profile-dem', 'DEM ' + terrain.dem)); }
      head.appendChild(el('span', 'dm-profile-least', least === null ? '' :
        'least clearance ' + fmt(least, 1) + ' m' +
        (terrain.min_clearance_m !== null && terrain.min_clearance_m !== undefined ?
          ' (at least ' + fmt(terrain.min_clearance_m, 1) + ' m)' : '')));
      host.appendChild(head);
      var W = Math.max(host.clientWidth || 0, 320);
      var H = Math.max((host.clientHeight || 0) - head.offsetHeight - 4, 120);
      var m = {l: 52, r: 12, t: 14, b: 26};
      var svg = svgEl('svg', {'class': 'dm-profile-svg', width: W, height: H,
                              viewBox: '0 0 ' + W + ' ' + H});
      host.appendChild(svg);
      var km = lay.length > 2000, unit = km ? 1000 : 1;
      var span = Math.max(lay.hi - lay.lo, 1), y0 = lay.lo - 0.12 * span, y1 = lay.hi + 0.18 * span;
      function X(s) { return m.l + (W - m.l - m.r) * s / lay.length; }
      function Y(z) { return m.t + (H - m.t - m.b) * (1 - (z - y0) / (y1 - y0)); }
      function pts(xs, zs) {
        return xs.map(function (x, i) { return X(x).toFixed(1) + ',' + Y(zs[i]).toFixed(1); }).join(' ');
      }
      var grid = svgEl('g', {'class': 'dm-prof-axes'});
      svg.appendChild(grid);
      ticks(y0, y1, 4).forEach(function (z) {
        grid.appendChild(svgEl('line', {x1: m.l, x2: W - m.r, y1: Y(z), y2: Y(z), 'class': 'dm-prof-grid'}));
        grid.appendChild(svgEl('text', {x: m.l - 4, y: Y(z) + 3, 'text-anchor': 'end'}, fmt(z, 0)));
      });
      ticks(0, lay.length / unit, 8).forEach(function (v) {
        grid.appendChild(svgEl('line', {x1: X(v * unit), x2: X(v * unit), y1: m.t, y2: H - m.b,
                                        'class': 'dm-prof-grid'}));
        grid.appendChild(svgEl('text', {x: X(v * unit), y: H - m.b + 12, 'text-anchor': 'middle'},
                               fmt(v, 2)));
      });
      grid.appendChild(svgEl('text', {x: W - m.r, y: H - 2, 'text-anchor': 'end'},
                             km ? 'km flown' : 'm flown'));
      grid.appendChild(svgEl('text', {x: 4, y: m.t - 3}, 'm AMSL'));
      var need = terrain.min_clearance_m;
      lay.items.forEach(function (it, k) {
        var p = it.p, xs = p.s_m.map(function (s) { return it.off + s; });
        var g = svgEl('g', {'class': 'dm-prof-flight'});
        var ground = 'M' + X(xs[0]).toFixed(1) + ',' + Y(y0).toFixed(1) + ' L' +
          pts(xs, p.ground_amsl_m).split(' ').join(' L') + ' L' +
          X(xs[xs.length - 1]).toFixed(1) + ',' + Y(y0).toFixed(1) + ' Z';
        g.appendChild(svgEl('path', {d: ground, 'class': 'dm-prof-ground'}));
        if (need !== null && need !== undefined) {
          g.appendChild(svgEl('polyline', {points: pts(xs, p.ground_amsl_m.map(function (z) {
            return z + need; })), 'class': 'dm-prof-clear'}));
        }
        g.appendChild(svgEl('polyline', {points: pts(xs, p.alt_amsl_m), 'class': 'dm-prof-alt'}));
        p.windows.forEach(function (w) {
          var n = 8, ws = [], wz = [];
          for (var i = 0; i <= n; i++) {
            var s = w[0] + (w[1] - w[0]) * i / n;
            ws.push(it.off + s);
            wz.push(interp(s, p.s_m, p.alt_amsl_m));
          }
          var line = svgEl('polyline', {points: pts(ws, wz), 'class': 'dm-prof-window'});
          line.appendChild(svgEl('title', {}, 'sensor ' + w[2] + ': upload from ' + fmtM(w[0]) +
                                 ' to ' + fmtM(w[1]) + ' flown'));
          g.appendChild(line);
        });
        if (lay.items.length > 1) {
          if (k) {
            g.appendChild(svgEl('line', {x1: X(it.off) - 2, x2: X(it.off) - 2, y1: m.t, y2: H - m.b,
                                         'class': 'dm-prof-sep'}));
          }
          g.appendChild(svgEl('text', {x: X(it.off) + 3, y: m.t + 9, 'class': 'dm-prof-label'},
                              p.label));
        }
        svg.appendChild(g);
      });
      if (lay.least) {
        var L = lay.least, mk = svgEl('g', {'class': 'dm-prof-least'});
        mk.appendChild(svgEl('line', {x1: X(L.x), x2: X(L.x), y1: Y(L.a), y2: Y(L.g)}));
        var left = L.x < 0.6 * lay.length;
        mk.appendChild(svgEl('text', {x: X(L.x) + (left ? 4 : -4), y: (Y(L.a) + Y(L.g)) / 2 + 3,
                                      'text-anchor': left ? 'start' : 'end'},
                             fmt(L.c, 1) + ' m'));
        svg.appendChild(mk);
      }
      /* a cursor: distance, ground, flight altitude and clearance under the pointer */
      var cur = svgEl('g', {'class': 'dm-prof-cursor', visibility: 'hidden'});
      var cl = svgEl('line', {y1: m.t, y2: H - m.b});
      var ct = svgEl('text', {y: m.t + 22});
      cur.appendChild(cl);
      cur.appendChild(ct);
      svg.appendChild(cur);
      svg.addEventListener('mousemove', function (ev) {
        var r = svg.getBoundingClientRect(), s = (ev.clientX - r.left - m.l) /
          (W - m.l - m.r) * lay.length, hit = null;
        lay.items.forEach(function (it) {
          var q = s - it.off;
          if (q >= 0 && q <= it.p.s_m[it.p.s_m.length - 1]) { hit = {it: it, q: q}; }
        });
        if (!hit) { cur.setAttribute('visibility', 'hidden'); return; }
        var gz = interp(hit.q, hit.it.p.s_m, hit.it.p.ground_amsl_m);
        var az = interp(hit.q, hit.it.p.s_m, hit.it.p.alt_amsl_m);
        cl.setAttribute('x1', X(s));
        cl.setAttribute('x2', X(s));
        var left = s < 0.6 * lay.length;
        ct.setAttribute('x', X(s) + (left ? 5 : -5));
        ct.setAttribute('text-anchor', left ? 'start' : 'end');
        ct.textContent = (lay.items.length > 1 ? hit.it.p.label + ', ' : '') + fmtM(hit.q) +
          ': ground ' + fmt(gz, 1) + ' m, flight ' + fmt(az, 1) + ' m, clearance ' +
          fmt(az - gz, 1) + ' m';
        cur.setAttribute('visibility', 'visible');
      });
      svg.addEventListener('mouseleave', function () { cur.setAttribute('visibility', 'hidden'); });
    }
    render();
    return {redraw: render};
  }

  /* linear interpolation of zs over the non-decreasing xs at x */
  function interp(x, xs, zs) {
    if (x <= xs[0]) { return zs[0]; }
    for (var i = 1; i < xs.length; i++) {
      if (x <= xs[i]) {
        var d = xs[i] - xs[i - 1];
        return d > 0 ? zs[i - 1] + (zs[i] - zs[i - 1]) * (x - xs[i - 1]) / d : zs[i];
      }
    }
    return zs[zs.length - 1];
  }

  function draw(container, data, opts) {
    opts = opts || {};
    var geographic = !!data.geographic;
    var map = L.map(container, {
      crs: geographic ? L.CRS.EPSG3857 : L.CRS.Simple,
      minZoom: geographic ? 1 : -14, maxZoom: geographic ? 19 : 6,
      zoomSnap: geographic ? 1 : 0.25, zoomDelta: geographic ? 1 : 0.5,
      attributionControl: true,
      /* SVG (one element per shape) up to a few thousand sensors, canvas beyond */
      preferCanvas: data.sensors.length > 3000
    });
    container.classList.add('dm-map', geographic ? 'dm-geo' : 'dm-metric');
    var summaryBox = null;
    map.attributionControl.setPrefix(
      '<a href="https://leafletjs.com" title="A JavaScript library for interactive maps">Leaflet</a>');

    var note = null;
    function setNote(text) {
      if (!note) {
        note = L.control({position: 'bottomleft'});
        note.onAdd = function () { return el('div', 'dm-note'); };
        note.addTo(map);
      }
      note.getContainer().textContent = text;
    }

    if (geographic && opts.tiles !== false && data.tiles) {
      if (global.navigator && global.navigator.onLine === false) {
        setNote('offline: plain background (no map tiles)');
      } else {
        var tiles = L.tileLayer(data.tiles.url, {
          maxZoom: data.tiles.max_zoom || 19,
          attribution: '&copy; <a href="https://www.openstreetmap.org/copyright">OpenStreetMap</a> contributors'
        });
        var loaded = 0, failed = 0;
        tiles.on('tileload', function () { loaded += 1; });
        tiles.on('tileerror', function () {
          failed += 1;
          if (loaded === 0 && failed >= 2 && map.hasLayer(tiles)) {
            map.removeLayer(tiles);
            setNote('map tiles unavailable (offline?): plain background');
          }
        });
        tiles.addTo(map);
      }
    }

    /* smaller markers where there are many */
    var nwp = 0;
    data.tracks.forEach(function (t) { nwp += t.waypoints.length; });
    var small = data.sensors.length + nwp > 400 ? 0.55 : 1;

    var uavs = [];
    data.tracks.forEach(function (t) { if (uavs.indexOf(t.uav) < 0) { uavs.push(t.uav); } });

    var groups = {
      airspace: L.featureGroup(), regions: L.featureGroup(), sensors: L.featureGroup(),
      path: L.featureGroup(), waypoints: L.featureGroup(), ends: L.featureGroup()
    };

    var areas = airspaceAreas(data);
    var buffer = data.airspace ? data.airspace.buffer_m : null;
    areas.forEach(function (a) {
      var nofly = a.kind === 'nofly';
      L.polygon(a.area.points, nofly ? {
        className: 'dm-nofly', color: '#c62828', weight: 1.5, opacity: 0.9,
        fillColor: '#e53935', fillOpacity: 0.25
      } : {
        className: 'dm-fence', color: '#37474f', weight: 2, opacity: 0.9, dashArray: '8 6',
        fill: false
      }).bindTooltip(tip(a.area.name, [
        ['kind', nofly ? 'no-fly zone' : 'fence (operating area)'],
        ['vertices', String(a.area.points.length)],
        ['buffer', nofly && buffer ? fmt(buffer, 1) + ' m' : null]
      ]), {sticky: true}).addTo(groups.airspace);
    });

    data.sensors.forEach(function (s) {
      var cls = s.served ? '' : ' dm-unserved';
      if (s.radius_m !== null && s.radius_m > 0) {
        L.circle(s.pos, {
          radius: s.radius_m, className: 'dm-region' + cls, color: s.served ? '#3b7dd8' : '#d62728',
          weight: 1, fillColor: s.served ? '#7fb2f0' : '#f2a0a0', fillOpacity: 0.22,
          interactive: false
        }).addTo(groups.regions);
      }
      var rows = [
        ['range', s.range_m === null ? null : fmt(s.range_m, 1) + ' m' +
          (data.altitude_m > 0 && s.radius_m !== null ? ' (ground radius ' + fmt(s.radius_m, 1) +
           ' m at ' + fmt(data.altitude_m, 1) + ' m altitude)' : '')],
        ['data', fmtBits(s.data_bits)],
        ['served at', servedText(s, data)],
        ['upload', windowText(s.window)],
        ['A1', s.a1_ok === null || s.a1_ok === undefined ? null :
          (s.a1_ok ? 'in range long enough' : 'in range shorter than the upload needs')]
      ];
      L.circleMarker(s.pos, {
        radius: 4.5 * small, className: 'dm-sensor' + cls, color: '#1b2733', weight: 1.5,
        fillColor: s.served ? '#ffffff' : '#d62728', fillOpacity: 1
      }).bindTooltip(tip('sensor ' + s.id, rows), {direction: 'top', offset: [0, -4]})
        .addTo(groups.sensors);
    });

    data.tracks.forEach(function (t, ti) {
      var colour = colourOf(uavs, t.uav);
      if (t.points.length >= 2) {
        L.polyline(t.points, {
          className: 'dm-track', color: colour, weight: 3, opacity: 0.9,
          smoothFactor: 0, noClip: true,
          dashArray: data.tracks.length > 1 && ti % 2 ? '8 5' : null
        }).bindTooltip(tip(t.label, [
          ['length', t.length_m === null ? null : fmtM(t.length_m)],
          ['duration', t.duration_s === null ? null : fmt(t.duration_s, 1) + ' s'],
          ['energy', t.energy]
        ]), {sticky: true}).addTo(groups.path);
      }
      var many = data.tracks.length > 1;
      t.waypoints.forEach(function (w) {
        var hold = w.hold_s !== null && w.hold_s > 0;
        L.circleMarker(w.pos, {
          radius: (hold ? 7 : 5.5) * small, className: 'dm-waypoint' + (hold ? ' dm-hold' : ''),
          color: colour, weight: small < 1 ? 1.5 : 2, fillColor: hold ? '#ffc83d' : '#ffffff', fillOpacity: 1
        }).bindTooltip(tip('waypoint ' + w.seq + (many ? ' (' + t.label + ')' : ''), [
          ['sequence', String(w.seq) + ' of ' + String(t.points.length - 2)],
          ['hold', w.hold_s === null ? null : fmt(w.hold_s, 1) + ' s'],
          ['serves', w.serves.length ? w.serves.join(', ') : 'none']
        ]), {direction: 'top', offset: [0, -5]}).addTo(groups.waypoints);
      });
      ['start', 'end'].forEach(function (k) {
        var p = t[k];
        if (!p) { return; }
        L.circleMarker(p.pos, {
          radius: 7, className: 'dm-' + k, color: '#1b2733', weight: 2,
          fillColor: k === 'start' ? '#2ca02c' : '#111111', fillOpacity: 1
        }).bindTooltip(tip(k + (many ? ' (' + t.label + ')' : ''), [
          ['hold', p.hold_s ? fmt(p.hold_s, 1) + ' s' : null],
          ['serves', p.serves.length ? p.serves.join(', ') : null]
        ]), {direction: 'top', offset: [0, -6]}).addTo(groups.ends);
      });
    });

    ['airspace', 'regions', 'path', 'sensors', 'waypoints', 'ends'].forEach(function (k) {
      groups[k].addTo(map);
    });

    L.control.scale({imperial: false, maxWidth: 160, position: 'bottomleft'}).addTo(map);

    if (data.summary && data.summary.length && opts.summary !== false) {
      var sum = L.control({position: 'topright'});
      sum.onAdd = function () {
        var box = el('div', 'dm-box dm-summary');
        box.appendChild(el('div', 'dm-box-title', data.title));
        var tbl = el('table');
        data.summary.forEach(function (r) {
          var tr = el('tr');
          tr.appendChild(el('th', null, r[0]));
          tr.appendChild(el('td', null, r[1]));
          tbl.appendChild(tr);
        });
        box.appendChild(tbl);
        L.DomEvent.disableClickPropagation(box);
        L.DomEvent.disableScrollPropagation(box);
        summaryBox = box;
        return box;
      };
      sum.addTo(map);
    }

    /* the terrain profile: in opts.profile (plan.html's panel under the map), else in a box
       at the bottom of the map (dronemule serve) */
    var profile = null, profileHost = null;
    var terrain = data.terrain;
    if (terrain && terrain.profiles && terrain.profiles.length && opts.profile !== false) {
      if (opts.profile && opts.profile.nodeType === 1) {
        profileHost = opts.profile;
      } else {
        var pc = L.control({position: 'bottomleft'});
        pc.onAdd = function () {
          var box = el('div', 'dm-box dm-profile-box');
          L.DomEvent.disableClickPropagation(box);
          L.DomEvent.disableScrollPropagation(box);
          return box;
        };
        pc.addTo(map);
        profileHost = pc.getContainer();
      }
      map.invalidateSize();
      profile = drawProfile(profileHost, terrain);
      global.addEventListener('resize', function () {
        if (!profileHost.classList.contains('dm-hidden')) { profile.redraw(); }
      });
    }

    var legend = L.control({position: 'bottomright'});
    legend.onAdd = function () {
      var box = el('div', 'dm-box dm-legend');
      function entry(key, label, swatchCls, colour) {
        var row = el('label', 'dm-legend-row');
        var cb = el('input');
        cb.type = 'checkbox';
        cb.checked = true;
        cb.addEventListener('change', function () {
          if (cb.checked) { groups[key].addTo(map); } else { map.removeLayer(groups[key]); }
        });
        var sw = el('span', 'dm-swatch ' + swatchCls);
        if (colour) { sw.style.borderColor = colour; if (swatchCls === 'dm-sw-line') { sw.style.background = colour; } }
        row.appendChild(cb);
        row.appendChild(sw);
        row.appendChild(el('span', null, label));
        box.appendChild(row);
        return row;
      }
      if (areas.length) {
        var hasNoFly = areas.some(function (a) { return a.kind === 'nofly'; });
        var hasFence = areas.some(function (a) { return a.kind === 'fence'; });
        entry('airspace', hasNoFly && hasFence ? 'no-fly zones, fence (dashed)' :
          hasNoFly ? 'no-fly zones' : 'fence (dashed)', hasNoFly ? 'dm-sw-nofly' : 'dm-sw-fence');
      }
      entry('regions', 'regions (range at altitude)', 'dm-sw-region');
      entry('sensors', 'sensors', 'dm-sw-sensor');
      if (uavs.length > 1) {
        uavs.forEach(function (u, i) {
          var r = entry('path', 'UAV ' + u, 'dm-sw-line', COLOURS[i % COLOURS.length]);
          if (i > 0) { r.querySelector('input').remove(); }
        });
      } else {
        entry('path', data.tracks.length > 1 ? 'sorties' : 'flight path', 'dm-sw-line', COLOURS[0]);
      }
      entry('waypoints', 'waypoints (amber: hold)', 'dm-sw-wp', COLOURS[0]);
      entry('ends', 'start / end', 'dm-sw-ends');
      if (profile) {
        var prow = el('label', 'dm-legend-row dm-legend-profile');
        var pcb = el('input');
        pcb.type = 'checkbox';
        pcb.checked = true;
        pcb.addEventListener('change', function () {
          profileHost.classList.toggle('dm-hidden', !pcb.checked);
          map.invalidateSize();
          if (pcb.checked) { profile.redraw(); }
        });
        prow.appendChild(pcb);
        prow.appendChild(el('span', 'dm-swatch dm-sw-profile'));
        prow.appendChild(el('span', null, 'terrain profile'));
        box.appendChild(prow);
      }
      L.DomEvent.disableClickPropagation(box);
      return box;
    };
    legend.addTo(map);

    /* fit the plan into the part of the map that the summary box and legend leave free */
    var b = boundsOf(data);
    if (b && b.isValid()) {
      var size = map.getSize();
      var side = 0;
      if (summaryBox && size.x > 2.2 * summaryBox.offsetWidth) {
        side = summaryBox.offsetWidth + 10;
      }
      map.fitBounds(b, {maxZoom: geographic ? 17 : 2, paddingTopLeft: [24, 24],
                        paddingBottomRight: [side + 16, 24]});
    } else {
      map.setView(geographic ? [20, 0] : [0, 0], geographic ? 2 : -6);
    }

    if (opts.onClick) {
      map.on('click', function (e) { opts.onClick(e.latlng, map); });
    }
    return {
      map: map, groups: groups, profile: profile,
      destroy: function () {
        if (profileHost && profileHost === opts.profile) {
          while (profileHost.firstChild) { profileHost.removeChild(profileHost.firstChild); }
        }
        map.remove();
        container.classList.remove('dm-map', 'dm-geo', 'dm-metric');
      }
    };
  }

  function readData(id) {
    return JSON.parse(document.getElementById(id).textContent);
  }

  global.DronemuleMap = {draw: draw, drawProfile: drawProfile, readData: readData, el: el,
                         fmt: fmt, fmtM: fmtM, colours: COLOURS};
})(window);
