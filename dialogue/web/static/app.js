/* normbot's page: the robot's question, answered by a tap, and a live view of what it learns.
   Plain ES5 (var, XMLHttpRequest, EventSource): the Android WebView of Pepper's tablet is old.
   The server sends {"part", "data"} events (dialogue/web/app.py); each part is drawn on its own. */
(function () {
  "use strict";
  var tokenMatch = /[?&]token=([^&#]+)/.exec(window.location.search);
  var token = tokenMatch ? decodeURIComponent(tokenMatch[1]) : null;
  var query = token ? "?token=" + encodeURIComponent(token) : "";
  var client = pageId();
  var state = { question: null, labels: [], op: "P", table: null, location: null, sending: null, ended: false };

  function $(id) { return document.getElementById(id); }
  function el(tag, cls, text) {
    var e = document.createElement(tag);
    if (cls) { e.className = cls; }
    if (text !== undefined && text !== null) { e.appendChild(document.createTextNode(String(text))); }
    return e;
  }
  function clear(node) { while (node.firstChild) { node.removeChild(node.firstChild); } }
  function show(node, on) { if (on) { node.classList.remove("hidden"); } else { node.classList.add("hidden"); } }
  function spoken(label) { return String(label).replace(/_/g, " "); }
  function pageId() {  /* kept over a reload, so the page knows the answers it gave itself */
    var id = null;
    try { id = window.sessionStorage.getItem("normbot-client"); } catch (e) { id = null; }
    if (!id) {
      id = "p" + Math.random().toString(36).slice(2, 10);
      try { window.sessionStorage.setItem("normbot-client", id); } catch (e2) { /* private mode */ }
    }
    return id;
  }
  function request(method, path, body, done) {
    var xhr = new XMLHttpRequest();
    xhr.open(method, path + (path.indexOf("?") < 0 ? query : (token ? "&token=" + encodeURIComponent(token) : "")));
    if (token) { xhr.setRequestHeader("X-Normbot-Token", token); }
    if (body !== null) { xhr.setRequestHeader("Content-Type", "application/json"); }
    xhr.onreadystatechange = function () {
      if (xhr.readyState !== 4) { return; }
      var data = null;
      try { data = JSON.parse(xhr.responseText); } catch (e) { data = null; }
      done(xhr.status, data);
    };
    xhr.send(body === null ? null : JSON.stringify(body));
  }

  /* -- the question ------------------------------------------------------------------------ */
  function who(answered) {
    if (answered.by === "page") { return answered.client === client ? "You answered" : "Answered on another page"; }
    if (answered.by === "keyboard") { return "Answered at the keyboard"; }
    if (answered.by === "speech") { return "Answered aloud"; }
    return "Answered by " + answered.by;
  }
  function drawQuestion() {
    var q = state.question;
    var open = !!(q && q.open) && !state.ended;
    $("question").textContent = q ? q.text : (state.ended ? "The session has ended." : "Waiting for the robot's first question\u2026");
    show($("yesno"), open && (q.kind === "yesno" || q.kind === "text"));
    show($("nameform"), open && (q.kind === "name" || q.kind === "text"));
    var buttons = document.querySelectorAll("#yesno button, #nameform button");
    for (var i = 0; i < buttons.length; i++) { buttons[i].disabled = !!state.sending; }
    var note = $("answered");
    note.className = "answered";
    if (state.ended) {
      note.textContent = "The session has ended; nothing more to answer.";
    } else if (q && !q.open && q.answered) {
      note.textContent = who(q.answered) + ": \u201c" + q.answered.reply + "\u201d. Waiting for the robot\u2026";
      if (!(q.answered.by === "page" && q.answered.client === client)) { note.className = "answered elsewhere"; }
    } else if (state.sending) {
      note.textContent = "Sending\u2026";
    } else {
      note.textContent = "";
    }
    if (open && (q.kind === "name" || q.kind === "text")) { drawChips(); }
  }
  function setQuestion(q) {
    var fresh = !state.question || !q || state.question.id !== q.id;
    state.question = q;
    state.labels = (q && q.labels) || [];
    if (fresh) {
      state.sending = null;
      $("name").value = "";
      $("namehint").textContent = "";
      $("namehint").className = "hint";
    }
    drawQuestion();
    if (fresh && q && q.open && q.kind === "name" && !("ontouchstart" in window)) { $("name").focus(); }
  }
  function answer(reply) {
    var q = state.question;
    if (!q || !q.open || state.sending === q.id || !reply) { return; }  /* a double tap sends once */
    state.sending = q.id;
    drawQuestion();
    request("POST", "api/answer", { id: q.id, reply: reply, client: client }, function (status, data) {
      if (state.sending === q.id) { state.sending = null; }
      if (data && data.question && state.question && data.question.id === state.question.id) {
        state.question = merge(state.question, data.question);
      } else if (status !== 200 && data && data.error) {
        $("answered").textContent = data.error;
      }
      drawQuestion();
    });
  }
  function merge(a, b) { var out = {}, k; for (k in a) { out[k] = a[k]; } for (k in b) { out[k] = b[k]; } return out; }

  function drawChips() {
    var box = $("chips"), typed = $("name").value.toLowerCase().replace(/^\s+/, "");
    clear(box);
    for (var i = 0; i < state.labels.length; i++) {
      var name = spoken(state.labels[i]);
      if (typed && name.indexOf(typed) !== 0 && name.replace(/ /g, "").indexOf(typed.replace(/ /g, "")) !== 0) { continue; }
      var chip = el("button", "chip", name);
      chip.type = "button";
      chip.setAttribute("data-name", name);
      chip.onclick = function () { answer(this.getAttribute("data-name")); };
      box.appendChild(chip);
    }
  }
  var hintTimer = null;
  function checkName() {
    var text = $("name").value;
    drawChips();
    if (hintTimer) { window.clearTimeout(hintTimer); }
    if (!text.replace(/\s/g, "")) { $("namehint").textContent = ""; return; }
    hintTimer = window.setTimeout(function () {
      request("GET", "api/label?text=" + encodeURIComponent(text), null, function (status, data) {
        var hint = $("namehint");
        if (!data || text !== $("name").value) { return; }
        hint.className = "hint";
        if (data.error) { hint.textContent = data.error; return; }
        if (data.known) { hint.textContent = "A place the robot knows: " + spoken(data.label) + "."; return; }
        if (data.near) {
          hint.className = "hint near";
          hint.textContent = "Close to the known \u201c" + spoken(data.near) + "\u201d: the robot will ask \u201cDid you mean " +
            spoken(data.near) + "?\u201d";
          return;
        }
        hint.textContent = "A new place: " + spoken(data.label) + ".";
      });
    }, 200);
  }

  /* -- the rest of the view ------------------------------------------------------------------ */
  function drawPlace(loc) {
    state.location = loc;
    if (!loc) { return; }
    var text = "place " + loc.id;
    if (loc.label) { text += " \u00b7 " + spoken(loc.label) + (loc.new ? " (new)" : ""); }
    else if (loc.prediction) { text += " \u00b7 looks like: " + spoken(loc.prediction); }
    $("place").textContent = text;
    if (state.table) { drawTable(); }
  }
  function drawDecisions(d) {
    var list = $("decisions");
    clear(list);
    $("decided").textContent = d && d.location ? "Decisions at " + d.location + (d.context ? " (" + spoken(d.context) + ")" : "")
      : "Decisions here";
    if (!d || !d.items || !d.items.length) { list.appendChild(el("li", "empty", "None yet: the robot decides after its questions.")); return; }
    for (var i = 0; i < d.items.length; i++) {
      var it = d.items[i], li = el("li");
      li.setAttribute("data-action", it.action);
      li.setAttribute("data-status", it.status);
      li.appendChild(el("span", "badge " + it.status, it.status));
      li.appendChild(el("span", "act", it.action));
      li.appendChild(el("span", "does", it.permitted ? "will do" : "won't do"));
      li.appendChild(el("span", "reason", it.reason));
      list.appendChild(li);
    }
  }
  function colour(op, bel, pl) {
    var mid = (bel + pl) / 2, width = pl - bel;
    var yes = op === "F" ? 1 - mid : mid;  /* green: may do it (F: not forbidden) */
    var sat = Math.round(62 * (1 - 0.75 * width));
    if (op === "O") { return "hsl(215," + sat + "%," + Math.round(94 - 34 * mid) + "%)"; }
    return "hsl(" + Math.round(120 * yes) + "," + sat + "%," + Math.round(78 - 10 * Math.abs(yes - 0.5)) + "%)";
  }
  function drawTable() {
    var t = state.table && state.table.operators && state.table.operators[state.op];
    var table = $("table"), here = state.location && state.location.label;
    clear(table);
    if (!t || !t.contexts.length) {
      var body = el("tbody"), row = el("tr");
      row.appendChild(el("td", "empty", "Nothing learned yet."));
      body.appendChild(row);
      table.appendChild(body);
      return;
    }
    var head = el("thead"), hr = el("tr");
    hr.appendChild(el("th", "act-name", "action"));
    for (var c = 0; c < t.contexts.length; c++) { hr.appendChild(el("th", null, spoken(t.contexts[c]))); }
    head.appendChild(hr);
    table.appendChild(head);
    var tbody = el("tbody");
    for (var r = 0; r < t.rows.length; r++) {
      var tr = el("tr");
      tr.appendChild(el("th", "act-name", t.rows[r].action));
      for (var k = 0; k < t.rows[r].cells.length; k++) {
        var cell = t.rows[r].cells[k], td = el("td", cell.bel === null ? "none" : null, cell.text);
        td.setAttribute("data-context", t.contexts[k]);
        td.setAttribute("data-action", t.rows[r].action);
        if (cell.bel !== null) { td.style.backgroundColor = colour(state.op, cell.bel, cell.pl); }
        if (t.contexts[k] === here) { td.className += " here"; }
        tr.appendChild(td);
      }
      tbody.appendChild(tr);
    }
    table.appendChild(tbody);
  }
  var SVG = "http://www.w3.org/2000/svg";
  function svg(tag, attrs, text) {
    var e = document.createElementNS(SVG, tag);
    for (var k in attrs) { e.setAttribute(k, attrs[k]); }
    if (text !== undefined) { e.appendChild(document.createTextNode(text)); }
    return e;
  }
  var lastCurve = null;
  function drawCurve(curve) {
    var box = $("curve"), pts = (curve && curve.points) || [];
    var W = Math.max(200, Math.round(box.getBoundingClientRect().width) || 320);  /* 1 unit = 1 px: round dots */
    lastCurve = curve;
    clear(box);
    box.setAttribute("viewBox", "0 0 " + W + " 150");
    var L = 34, R = W - 8, T = 22, B = 130, n = pts.length;
    for (var g = 0; g <= 4; g++) {
      var gy = B - (B - T) * g / 4;
      box.appendChild(svg("line", { "class": g ? "gridline" : "axis", x1: L, x2: R, y1: gy, y2: gy }));
      box.appendChild(svg("text", { x: 2, y: gy + 3 }, (g * 25) + "%"));
    }
    box.appendChild(svg("text", { x: 2, y: 13 }, "guess"));
    if (!n) { box.appendChild(svg("text", { x: L + 6, y: (T + B) / 2 }, "after the first place")); return; }
    function x(i) { return n === 1 ? (L + R) / 2 : L + 8 + (R - L - 16) * i / (n - 1); }
    var path = "";
    for (var i = 0; i < n; i++) {
      var p = pts[i], px = x(i), py = B - (B - T) * (p.settled || 0);
      path += (i ? " L" : "M") + px.toFixed(1) + " " + py.toFixed(1);
      box.appendChild(svg("circle", { "class": "pt", cx: px, cy: py, r: 3.2 }));
      if (p.prediction_right !== null && p.prediction_right !== undefined) {
        box.appendChild(svg("circle", { cx: px, cy: 10, r: 4.5, fill: p.prediction_right ? "#1f8a4c" : "#c0392b" }));
      }
      if (n <= 12 || i % Math.ceil(n / 12) === 0) { box.appendChild(svg("text", { x: px - 3, y: B + 13 }, String(i + 1))); }
    }
    box.insertBefore(svg("path", { "class": "line", d: path }), box.firstChild);
  }
  var frameLoading = false, framePending = null;
  function drawFrame(f) {
    if (!f) { return; }
    if (frameLoading) { framePending = f; return; }
    frameLoading = true;
    var img = $("frame");
    img.onload = img.onerror = function () {
      frameLoading = false;
      show(img, true);
      show($("noframe"), false);
      if (framePending) { var next = framePending; framePending = null; drawFrame(next); }
    };
    img.src = "api/frame?v=" + f.version + (token ? "&token=" + encodeURIComponent(token) : "");
  }
  function drawLog(lines) {
    var log = $("log");
    clear(log);
    lines = lines || [];
    for (var i = Math.max(0, lines.length - 14); i < lines.length; i++) {
      var li = el("li", lines[i].who);
      li.appendChild(el("span", "who", lines[i].who === "robot" ? "robot" : "human"));
      li.appendChild(document.createTextNode(lines[i].text));
      if (lines[i].by && lines[i].by !== "page") { li.appendChild(el("span", "by", " (" + lines[i].by + ")")); }
      log.appendChild(li);
    }
    log.scrollTop = log.scrollHeight;
  }
  function setConn(text, cls) { var c = $("conn"); c.textContent = text; c.className = "conn " + cls; }

  var draw = {
    session: function (s) { if (s && s.state === "ended") { end(); } },
    question: setQuestion,
    status: function (s) { $("status").textContent = s && s.text ? "Robot: " + s.text : ""; },
    location: drawPlace,
    frame: drawFrame,
    decisions: drawDecisions,
    table: function (t) { state.table = t; drawTable(); },
    curve: drawCurve,
    log: drawLog
  };
  var source = null;
  function end() {
    state.ended = true;
    if (source) { source.close(); }
    setConn("session ended", "ended");
    drawQuestion();
  }
  function connect() {
    source = new EventSource("api/events" + query);
    source.onopen = function () { setConn("live", "on"); };
    source.onerror = function () { if (!state.ended) { setConn("reconnecting\u2026", "off"); } };  /* it retries by itself */
    source.onmessage = function (e) {
      var m = JSON.parse(e.data);
      if (m.part === "end") { end(); return; }
      if (draw[m.part]) { draw[m.part](m.data); }
    };
  }

  var answers = document.querySelectorAll("#yesno button");
  for (var i = 0; i < answers.length; i++) {
    answers[i].onclick = function () { answer(this.getAttribute("data-reply")); };
  }
  $("nameform").onsubmit = function (e) { e.preventDefault(); answer($("name").value.replace(/^\s+|\s+$/g, "")); };
  $("name").oninput = checkName;
  window.addEventListener("resize", function () { drawCurve(lastCurve); });
  var tabs = document.querySelectorAll("#tabs .tab");
  for (var t = 0; t < tabs.length; t++) {
    tabs[t].onclick = function () {
      for (var j = 0; j < tabs.length; j++) { tabs[j].className = "tab" + (tabs[j] === this ? " on" : ""); }
      state.op = this.getAttribute("data-op");
      drawTable();
    };
  }
  connect();
}());
