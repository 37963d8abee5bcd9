/* dronemule serve: the page. Talks to the JSON API of dronemule.web.app and draws with
 * plan_map.js (the same code as plan.html). Every string from the server is set as text. */
(function () {
  'use strict';
  var DM = window.DronemuleMap;
  var el = DM.el;
  var $ = function (id) { return document.getElementById(id); };
  var API = {plan: '/api/plans', range: '/api/ranges'};
  var state = {kind: 'plan', file: null, options: {plan: [], range: []}, map: null,
               pick: null, job: null, poll: null, geographic: null, pickMarks: {}};

  function setError(msg) {
    $('error').textContent = msg ? 'error: ' + msg : '';
    if (msg) { $('warnings').textContent = ''; }
  }
  function setStatus(msg) { $('status').textContent = msg || ''; }

  function showMap(data) {
    if (state.map) { state.map.destroy(); state.map = null; }
    var box = $('map');
    box.textContent = '';
    if (!data) {
      box.appendChild(el('div', 'map-empty', 'Choose a sensors file to see the deployment'));
      return;
    }
    state.geographic = !!data.geographic;
    state.map = DM.draw(box, data, {onClick: onMapClick});
    $('start-unit').textContent = state.geographic ? 'LAT,LON' : 'X,Y metres';
    state.pickMarks = {};
    ['f-start', 'f-end'].forEach(markPoint);
  }

  function parsePoint(text) {
    var p = String(text || '').split(',');
    if (p.length !== 2) { return null; }
    var a = parseFloat(p[0]), b = parseFloat(p[1]);
    return isFinite(a) && isFinite(b) ? [a, b] : null;
  }

  function markPoint(id) {
    if (!state.map) { return; }
    var m = state.pickMarks[id];
    if (m) { state.map.map.removeLayer(m); delete state.pickMarks[id]; }
    var p = parsePoint($(id).value);
    if (!p) { return; }
    var ll = state.geographic ? p : [p[1], p[0]];
    state.pickMarks[id] = L.circleMarker(ll, {
      radius: 6, className: 'dm-pick', color: '#1b2733', weight: 2, dashArray: '3 2',
      fillColor: id === 'f-start' ? '#2ca02c' : '#111111', fillOpacity: 0.5, interactive: false
    }).addTo(state.map.map);
  }

  function onMapClick(latlng) {
    if (!state.pick) { return; }
    var v = state.geographic ? latlng.lat.toFixed(6) + ',' + latlng.lng.toFixed(6)
      : latlng.lng.toFixed(1) + ',' + latlng.lat.toFixed(1);
    $(state.pick).value = v;
    markPoint(state.pick);
    setPick(null);
  }

  function setPick(id) {
    state.pick = id;
    document.querySelectorAll('button.pick').forEach(function (b) {
      b.classList.toggle('active', b.dataset.target === id);
    });
    var hint = $('map-hint');
    hint.textContent = id ? 'click the map to set the ' + (id === 'f-start' ? 'start' : 'end') : '';
    hint.classList.toggle('on', !!id);
  }

  function scopeOf(node) {
    if (node.closest('.only-plan')) { return 'plan'; }
    if (node.closest('.only-range')) { return 'range'; }
    return null;
  }

  function fields(kind) {
    var names = state.options[kind].map(function (o) { return o.name; });
    var out = [];
    document.querySelectorAll('[data-field]').forEach(function (node) {
      var scope = scopeOf(node);
      if (scope && scope !== kind) { return; }
      var name = node.dataset.field;
      if (names.indexOf(name) < 0) { return; }
      var v = node.type === 'checkbox' ? (node.checked ? 'true' : '') : node.value.trim();
      if (v !== '') { out.push([name, v]); }
    });
    return out;
  }

  function buildAdvanced() {
    var box = $('advanced-fields');
    box.textContent = '';
    ['plan', 'range'].forEach(function (kind) {
      var wrap = el('div', kind === 'plan' ? 'only-plan' : 'only-range');
      var shown = {};
      document.querySelectorAll('[data-field]').forEach(function (node) {
        var s = scopeOf(node);
        if (!s || s === kind) { shown[node.dataset.field] = true; }
        var lab = node.closest('label');
        if (lab && !lab.title && (!node.dataset.kind || node.dataset.kind === kind)) {
          state.options[kind].forEach(function (o) {
            if (o.name === node.dataset.field && o.help) { lab.title = o.help; }
          });
        }
      });
      state.options[kind].forEach(function (o) {
        if (shown[o.name]) { return; }
        var lab = el('label');
        lab.title = o.help || '';
        var label = o.label || o.name.replace(/_/g, ' ');
        var input;
        if (o.flag) {
          lab.className = 'check';
          input = el('input');
          input.type = 'checkbox';
          input.checked = o.default === true;
          lab.appendChild(input);
          lab.appendChild(document.createTextNode(' ' + label));
        } else {
          lab.appendChild(document.createTextNode(label));
          if (o.choices) {
            input = el('select');
            if (o.default === null || o.default === undefined) {
              input.appendChild(el('option', null, ''));
            }
            o.choices.forEach(function (c) {
              var opt = el('option', null, String(c));
              opt.value = String(c);
              if (String(c) === String(o.default)) { opt.selected = true; opt.defaultSelected = true; }
              input.appendChild(opt);
            });
          } else {
            input = el('input');
            input.placeholder = o.placeholder === null || o.placeholder === undefined ? (o.metavar || '') : String(o.placeholder);
          }
          lab.appendChild(input);
        }
        input.dataset.field = o.name;
        wrap.appendChild(lab);
      });
      box.appendChild(wrap);
    });
  }

  function setKind(kind) {
    state.kind = kind;
    document.body.classList.toggle('kind-plan', kind === 'plan');
    document.body.classList.toggle('kind-range', kind === 'range');
    document.querySelectorAll('.tab').forEach(function (t) {
      t.classList.toggle('active', t.dataset.kind === kind);
    });
    $('run').textContent = kind === 'plan' ? 'Plan' : 'Find r*';
  }

  function chooseFile(file) {
    if (!file) { return; }
    state.file = file;
    $('results').hidden = true;
    $('warnings').textContent = '';
    $('drop-text').textContent = file.name;
    setError('');
    var fd = new FormData();
    fd.append('sensors', file, file.name);
    var r = $('f-range').value.trim();
    if (r) { fd.append('range', r); }
    fetch('/api/preview', {method: 'POST', body: fd}).then(function (resp) {
      return resp.json().then(function (body) { return [resp, body]; });
    }).then(function (rb) {
      if (!rb[0].ok) { setError(rb[1].error || ('HTTP ' + rb[0].status)); return; }
      var body = rb[1];
      if (body.start && !$('f-start').value) { $('f-start').value = body.start.join(','); }
      showMap(body.map);
      setStatus(body.n + ' sensors' + (body.geographic ? ' (geographic)' : ' (metres)'));
    }).catch(function (e) { setError(String(e)); });
  }

  function download(kind, id, name) {
    var a = el('a', null, name);
    a.href = API[kind] + '/' + encodeURIComponent(id) + '/files/' + encodeURIComponent(name);
    a.setAttribute('download', name);
    a.dataset.file = name;
    return a;
  }

  function fillTable(data) {
    var body = document.querySelector('#sensor-table tbody');
    body.textContent = '';
    data.sensors.forEach(function (s) {
      var tr = el('tr');
      tr.appendChild(el('td', 'sensor-id', s.id));
      tr.appendChild(el('td', null, s.range_m === null ? '-' : DM.fmt(s.range_m, 0) + ' m'));
      var w = s.waypoint;
      tr.appendChild(el('td', null, !w ? (s.served ? 'yes' : 'not served')
        : (w.role === 'waypoint' ? 'waypoint ' + w.seq : w.role)));
      var win = s.window;
      tr.appendChild(el('td', null, win && win.t_start_s !== null
        ? DM.fmt(win.t_start_s, 1) + '-' + DM.fmt(win.t_end_s, 1) + ' s' : '-'));
      body.appendChild(tr);
    });
  }

  var SVGNS = 'http://www.w3.org/2000/svg';
  function svg(tag, attrs, text) {
    var e = document.createElementNS(SVGNS, tag);
    Object.keys(attrs || {}).forEach(function (k) { e.setAttribute(k, attrs[k]); });
    if (text !== undefined) { e.textContent = text; }
    return e;
  }

  function niceTicks(lo, hi, n) {
    var span = hi - lo || 1, step = Math.pow(10, Math.floor(Math.log10(span / n)));
    [1, 2, 5, 10].some(function (m) { if (span / (step * m) <= n) { step *= m; return true; } return false; });
    var out = [];
    for (var v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) { out.push(v); }
    return out;
  }

  function drawCurve(rng) {
    var box = $('curve');
    box.textContent = '';
    var rows = (rng.curve || []).filter(function (r) { return r.r_m !== null && r.cost_j !== null; });
    if (!rows.length) { return; }
    var W = 340, H = 220, L0 = 52, R0 = 10, T0 = 10, B0 = 30;
    var xs = rows.map(function (r) { return r.r_m; });
    var ys = [];
    rows.forEach(function (r) { ys.push(r.cost_j); if (r.e_uav_j !== null) { ys.push(r.e_uav_j); } });
    var x0 = Math.min.apply(null, xs), x1 = Math.max.apply(null, xs);
    var y0 = 0, y1 = Math.max.apply(null, ys) * 1.05;
    var sx = function (x) { return L0 + (x - x0) / ((x1 - x0) || 1) * (W - L0 - R0); };
    var sy = function (y) { return H - B0 - (y - y0) / ((y1 - y0) || 1) * (H - T0 - B0); };
    var s = svg('svg', {viewBox: '0 0 ' + W + ' ' + H, role: 'img', id: 'curve-svg'});
    if (rng.r_uav_min_m !== null && rng.r_s_max_m !== null) {
      var a = Math.max(rng.r_uav_min_m, x0), b = Math.min(rng.r_s_max_m, x1);
      if (b > a) {
        s.appendChild(svg('rect', {x: sx(a), y: T0, width: sx(b) - sx(a), height: H - T0 - B0,
          fill: '#dff0d8', 'class': 'feasible'}));
      }
    }
    niceTicks(x0, x1, 5).forEach(function (t) {
      s.appendChild(svg('line', {x1: sx(t), x2: sx(t), y1: H - B0, y2: H - B0 + 4, 'class': 'axis'}));
      s.appendChild(svg('text', {x: sx(t), y: H - B0 + 15, 'text-anchor': 'middle'}, DM.fmt(t / 1000, 1)));
    });
    niceTicks(y0, y1, 5).forEach(function (t) {
      s.appendChild(svg('line', {x1: L0 - 4, x2: L0, y1: sy(t), y2: sy(t), 'class': 'axis'}));
      s.appendChild(svg('text', {x: L0 - 6, y: sy(t) + 3, 'text-anchor': 'end'}, DM.fmt(t / 1000, 0)));
    });
    s.appendChild(svg('line', {x1: L0, x2: W - R0, y1: H - B0, y2: H - B0, 'class': 'axis'}));
    s.appendChild(svg('line', {x1: L0, x2: L0, y1: T0, y2: H - B0, 'class': 'axis'}));
    s.appendChild(svg('text', {x: (L0 + W - R0) / 2, y: H - 3, 'text-anchor': 'middle'}, 'range r (km)'));
    s.appendChild(svg('text', {x: 10, y: (T0 + H - B0) / 2, 'text-anchor': 'middle',
      transform: 'rotate(-90 10 ' + (T0 + H - B0) / 2 + ')'}, 'energy (kJ)'));
    function line(key, colour, cls) {
      var pts = rows.filter(function (r) { return r[key] !== null; })
        .map(function (r) { return sx(r.r_m).toFixed(1) + ',' + sy(r[key]).toFixed(1); });
      if (pts.length > 1) {
        s.appendChild(svg('polyline', {points: pts.join(' '), fill: 'none', stroke: colour,
          'stroke-width': 2, 'class': cls}));
      }
    }
    line('e_uav_j', '#8a949d', 'e-uav');
    line('cost_j', '#1f63b4', 'cost');
    if (rng.r_star_m !== null && rng.cost_j !== null) {
      s.appendChild(svg('line', {x1: sx(rng.r_star_m), x2: sx(rng.r_star_m), y1: T0, y2: H - B0,
        stroke: '#d6452a', 'stroke-dasharray': '4 3'}));
      s.appendChild(svg('circle', {cx: sx(rng.r_star_m), cy: sy(rng.cost_j), r: 4,
        fill: '#d6452a', 'class': 'r-star'}));
    }
    box.appendChild(s);
    var leg = el('p', 'small');
    leg.textContent = 'blue: C(r) = \u03bb E_s + E_uav; grey: E_uav; green: feasible [r_uav*, r_s*]; red: r*';
    box.appendChild(leg);
    var km = function (v) { return v === null ? '-' : DM.fmt(v / 1000, 3) + ' km'; };
    $('range-summary').textContent = 'r* = ' + km(rng.r_star_m) + ' in [' + km(rng.r_uav_min_m) +
      ', ' + km(rng.r_s_max_m) + ']; cost ' + DM.fmt(rng.cost_j, 0) + ' J, flight ' +
      km(rng.distance_m);
  }

  function showResult(kind, body) {
    $('results').hidden = false;
    var dl = $('downloads');
    dl.textContent = '';
    (body.files || []).forEach(function (n) { dl.appendChild(download(kind, body.id, n)); });
    if (body.map) { showMap(body.map); fillTable(body.map); }
    $('curve-box').hidden = !(kind === 'range' && body.range);
    if (kind === 'range' && body.range) { drawCurve(body.range); }
    showContinue(kind, body);
  }

  function sortieNames(plan) {
    if (!plan.sorties || !plan.sorties.length) { return [{name: 'u1s1', ferry: false}]; }
    return plan.sorties.map(function (s) {
      // a ferry flight moves the UAV between bases and collects nothing
      return {name: 'u' + s.uav + 's' + s.index, ferry: !(s.sensors && s.sensors.length)};
    });
  }

  function showContinue(kind, body) {
    var box = $('continue');
    var ok = kind === 'plan' && body.plan && (body.status === 'done' || body.status === 'stopped');
    box.hidden = !ok;
    state.contJob = ok ? body.id : null;
    var list = $('cont-sorties');
    list.textContent = '';
    if (!ok) { return; }
    $('cont-reached').value = '';
    $('cont-collected').value = '';
    sortieNames(body.plan).forEach(function (s) {
      var lab = el('label', 'check');
      var cb = el('input');
      cb.type = 'checkbox';
      cb.dataset.sortie = s.name;
      lab.appendChild(cb);
      lab.appendChild(document.createTextNode(' ' + s.name +
                                              (s.ferry ? ', ferry (no sensor)' : '')));
      list.appendChild(lab);
    });
  }

  function continuePlan() {
    if (!state.contJob) { return; }
    setError('');
    var flown = [];
    document.querySelectorAll('#cont-sorties input[data-sortie]').forEach(function (cb) {
      if (cb.checked) { flown.push(cb.dataset.sortie); }
    });
    var fd = new FormData();
    fd.append('flown', flown.join(','));
    fd.append('reached', $('cont-reached').value);
    fd.append('collected', $('cont-collected').value);
    var t = $('f-time_limit').value.trim();
    if (t) { fd.append('time_limit', t); }
    running(true);
    $('cont-run').disabled = true;
    $('warnings').textContent = '';
    setStatus('continuing...');
    postJob(API.plan + '/' + encodeURIComponent(state.contJob) + '/continue', fd, 'plan',
            function () { $('cont-run').disabled = false; });
  }

  // post a new job; on acceptance follow it like any job (``done`` runs either way)
  function postJob(url, fd, kind, done) {
    fetch(url, {method: 'POST', body: fd}).then(function (resp) {
      return resp.json().then(function (b) { return [resp, b]; });
    }).then(function (rb) {
      if (done) { done(); }
      if (!rb[0].ok) {
        running(false);
        setStatus('');
        setError(rb[1].error || ('HTTP ' + rb[0].status));
        return;
      }
      state.job = rb[1].id;
      state.jobKind = kind;
      setStatus('queued');
      poll(kind, rb[1].id);
    }).catch(function (e) {
      if (done) { done(); }
      running(false); setStatus(''); setError(String(e));
    });
  }

  function poll(kind, id) {
    fetch(API[kind] + '/' + encodeURIComponent(id)).then(function (resp) {
      return resp.json().then(function (b) { return [resp, b]; });
    }).then(function (rb) {
      var body = rb[1];
      if (state.job !== id) { return; }
      if (body.status === 'queued') { setStatus('queued: waiting for a free worker'); }
      else if (body.status === 'running') {
        setStatus('running ' + DM.fmt(body.elapsed_s || 0, 0) + ' s' +
                  (body.progress ? '\n' + body.progress : ': reading and planning...'));
      }
      if (body.status === 'queued' || body.status === 'running') {
        state.poll = setTimeout(function () { poll(kind, id); }, 500);
        return;
      }
      running(false);
      if (body.status === 'failed') {
        setStatus('');
        setError(body.error || ('HTTP ' + rb[0].status));
        return;
      }
      var msg = body.status === 'stopped' ? 'stopped: ' : 'done: ';
      setStatus(msg + String(body.message || body.error || '').split('; wrote ')[0]);
      var warn = $('warnings');
      warn.textContent = '';
      (body.warnings || []).forEach(function (w) { warn.appendChild(el('div', null, 'warning: ' + w)); });
      showResult(kind, body);
    }).catch(function (e) {
      running(false);
      setError('lost the server: ' + String(e));
    });
  }

  function running(on) {
    $('run').disabled = on;
    $('stop').disabled = !on;
  }

  function submit(ev) {
    ev.preventDefault();
    setError('');
    if (!state.file) { setError('choose a sensors file first'); return; }
    var kind = state.kind;
    var fd = new FormData();
    fd.append('sensors', state.file, state.file.name);
    fields(kind).forEach(function (f) { fd.append(f[0], f[1]); });
    running(true);
    $('warnings').textContent = '';
    setStatus('uploading...');
    postJob(API[kind], fd, kind, null);
  }

  function stop() {
    if (!state.job) { return; }
    $('stop').disabled = true;
    setStatus('stopping: keeping the best plan so far...');
    fetch(API[state.jobKind] + '/' + encodeURIComponent(state.job) + '/stop', {method: 'POST'});
  }

  function init() {
    setKind('plan');
    showMap(null);
    $('form').addEventListener('submit', submit);
    $('stop').addEventListener('click', stop);
    $('cont-run').addEventListener('click', continuePlan);
    $('sensors').addEventListener('change', function () { chooseFile(this.files[0]); });
    var drop = $('drop');
    ['dragenter', 'dragover'].forEach(function (t) {
      drop.addEventListener(t, function (e) { e.preventDefault(); drop.classList.add('over'); });
    });
    ['dragleave', 'drop'].forEach(function (t) {
      drop.addEventListener(t, function () { drop.classList.remove('over'); });
    });
    drop.addEventListener('drop', function (e) {
      e.preventDefault();
      if (e.dataTransfer && e.dataTransfer.files.length) { chooseFile(e.dataTransfer.files[0]); }
    });
    document.querySelectorAll('button.pick').forEach(function (b) {
      b.addEventListener('click', function () {
        setPick(state.pick === b.dataset.target ? null : b.dataset.target);
      });
    });
    ['f-start', 'f-end'].forEach(function (id) {
      $(id).addEventListener('change', function () { markPoint(id); });
    });
    document.querySelectorAll('.tab').forEach(function (t) {
      t.addEventListener('click', function () { setKind(t.dataset.kind); });
    });
    fetch('/api/options').then(function (r) { return r.json(); }).then(function (o) {
      state.options = o;
      buildAdvanced();
    }).catch(function (e) { setError('cannot read the options: ' + String(e)); });
  }

  init();
})();
