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
      map: map, groups: groups,
      destroy: function () {
        map.remove();
        container.classList.remove('dm-map', 'dm-geo', 'dm-metric');
      }
    };
  }

  function readData(id) {
    return JSON.parse(document.getElementById(id).textContent);
  }

  global.DronemuleMap = {draw: draw, readData: readData, el: el, fmt: fmt, fmtM: fmtM,
                         colours: COLOURS};
})(window);
