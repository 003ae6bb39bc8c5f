/* normbot's page: the robot's question, answered by a tap, and a live view of what it learns.
   Plain ES5 (var, XMLHttpRequest, EventSource): the Android WebView of Pepper's tablet is old.
   The server sends {"part", "data"} events (dialogue/web/app.py); each part is drawn on its own. */
(function () {
  "use strict";
  var tokenMatch = /[?&]token=([^&#]+)/.exec(window.location.search);
  var token = tokenMatch ? decodeURIComponent(tokenMatch[1]) : null;
  var query = token ? "?token=" + encodeURIComponent(token) : "";
  var client = pageId();
  var state = { question: null, labels: [], rooms: [], common: [], op: "P", table: null, location: null, sending: null,
                ended: false, summary: null, unreachable: false, gone: false, failed: null, session: null,
                frame: null, prompt: null, decisions: null, numbers: false, forget: null, forgetAsk: null, settling: null, settled: null,
                forgetSending: false, forgetError: null };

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
  /* a place's id in words: "01-a_kitchen" -> "place 1 (a kitchen)", "loc-3" -> "place 3" */
  function placeName(id) {
    var m = /^(?:loc-)?0*(\d+)(?:[-_ ]+(.*))?$/.exec(String(id || ""));
    if (!m) { return spoken(String(id || "")).replace(/-/g, " "); }
    return "place " + m[1] + (m[2] ? " (" + spoken(m[2]).replace(/-/g, " ") + ")" : "");
  }
  /* an action's name in words, when the robot did not send its phrase: "talkLoudly" -> "talk loudly" */
  function actionWords(it) { return it.phrase || String(it.action).replace(/([a-z])([A-Z])/g, "$1 $2").toLowerCase(); }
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
  /* between places: the last question was asked at another place than the one the robot is at now */
  function between() {
    var q = state.question, loc = state.location;
    return !!(q && !q.open && loc && loc.id && q.place && q.place !== loc.id);
  }
  function drawQuestion() {
    var q = state.question, over = state.ended || !!state.summary || state.gone;
    var open = !!(q && q.open) && !over;
    var prompt = !over && !open && state.prompt;  /* the robot waits at its keyboard, between places */
    var moving = !over && !open && !prompt && between();
    var title;
    if (state.gone) { title = "This page belongs to an earlier session"; }
    else if (state.ended && !state.summary) { title = "The session has ended."; }
    else if (prompt) { title = state.prompt; }
    else if (moving) { title = "Looking around the next place"; }
    else { title = q ? q.text : "Waiting for the robot's first question\u2026"; }
    $("question").textContent = title;
    var next = $("nextplace");
    next.textContent = moving ? placeName(state.location.id) + (state.location.prediction && state.location.prediction !== "unknown"
      ? " \u00b7 it looks like: " + spoken(state.location.prediction) : "") : "";
    show(next, moving);
    show($("status"), !moving && !prompt);  /* the title says it */
    document.body.className = (state.gone ? "gone" : "") + (state.numbers ? " numbers" : "");
    show($("ask"), !state.summary || state.gone);
    show($("yesno"), open && (q.kind === "yesno" || q.kind === "text"));
    show($("nameform"), open && (q.kind === "name" || q.kind === "text"));
    var buttons = document.querySelectorAll("#yesno button, #nameform button, #nameform input");
    for (var i = 0; i < buttons.length; i++) { buttons[i].disabled = !!state.sending || state.unreachable || state.settling !== null; }
    var note = $("answered");
    note.className = "answered";
    if (state.gone) {
      note.textContent = "The robot's program was started again on another state folder, so this address no " +
        "longer works. Ask the robot's operator for the new address (it is printed at the robot's terminal).";
      note.className = "answered elsewhere";
    } else if (state.ended && !state.summary) {
      note.textContent = "Nothing more to answer.";
    } else if (prompt) {
      note.textContent = "The robot waits for this at its keyboard: do it there, then press Enter.";
    } else if (moving) {
      note.textContent = "The robot has your answers about the last place; its next question comes when it has looked around.";
    } else if (state.failed) {
      note.textContent = state.failed;
      note.className = "answered elsewhere";
    } else if (q && !q.open && q.answered) {
      note.textContent = who(q.answered) + ": \u201c" + q.answered.reply + "\u201d. Waiting for the robot\u2026";
      if (!(q.answered.by === "page" && q.answered.client === client)) { note.className = "answered elsewhere"; }
    } else if (state.sending) {
      note.textContent = "Sending\u2026";
    } else if (open && state.unreachable) {
      note.textContent = "The robot cannot be reached: answer once it is back.";
    } else {
      note.textContent = "";
    }
    if (open && (q.kind === "name" || q.kind === "text")) { drawChips(); }
    drawFrameShown();
  }
  /* keyboard and switch users land on the next question's first answer, not on <body> */
  function focusAnswer() {
    var q = state.question, active = document.activeElement;
    if (!q || !q.open || state.unreachable) { return; }
    if (active && active !== document.body && !$("ask").contains(active)) { return; }  /* elsewhere on purpose */
    if (q.kind === "name") {
      if (!("ontouchstart" in window)) { $("name").focus(); }  /* no keyboard popping up on a phone */
      return;
    }
    var first = document.querySelector("#yesno button");
    if (first && !first.disabled) { first.focus(); }
  }
  /* A new question's answers are held back this long after it is drawn: a second tap (or Enter)
     meant for the last question would otherwise answer one the person has not read (found in
     review: a double tap 150 ms apart answered "talk loudly" and then "talk quietly"). */
  var SETTLE_MS = 600;
  function setQuestion(q) {
    var fresh = !state.question || !q || state.question.id !== q.id;
    state.question = q;
    state.labels = (q && q.labels) || [];
    if (q && q.rooms) { state.rooms = q.rooms; }  /* an older robot sent them with each question */
    if (q && q.common) { state.common = q.common; }
    if (fresh) {
      state.sending = null;
      state.failed = null;
      $("name").value = "";
      $("namehint").textContent = "";
      $("namehint").className = "hint";
      if (q && q.open && q.id !== state.settled) {  /* once per question: not again when it is sent again */
        var settling = state.settling = state.settled = q.id;
        window.setTimeout(function () {
          if (state.settling !== settling) { return; }
          state.settling = null;
          drawQuestion();
          if (state.question && state.question.id === settling) { focusAnswer(); }
        }, SETTLE_MS);
      }
    }
    drawQuestion();
  }
  function answer(reply) {
    var q = state.question;
    if (!q || !q.open || state.sending === q.id || !reply || state.unreachable) { return; }  /* a double tap sends once */
    if (state.settling === q.id) { return; }  /* drawn a moment ago: a tap meant for the last question */
    state.sending = q.id;
    state.failed = null;
    $("question").focus();  /* the answer's button is disabled now: focus stays in the question card */
    drawQuestion();
    request("POST", "api/answer", { id: q.id, reply: reply, client: client }, function (status, data) {
      if (state.sending === q.id) { state.sending = null; }
      if (status === 0) {  /* no reply at all: the robot's program is gone or the network is */
        state.failed = "Not sent: the robot cannot be reached. Tap again once it is back.";
        lost();
      } else if (data && data.question && state.question && data.question.id === state.question.id) {
        state.question = merge(state.question, data.question);
      } else if (status !== 200 && data && data.error) {
        state.failed = data.error;
      }
      drawQuestion();
    });
  }
  function merge(a, b) { var out = {}, k; for (k in a) { out[k] = a[k]; } for (k in b) { out[k] = b[k]; } return out; }

  /* -- naming a place by taps: the places the robot knows, then common indoor room types ------ */
  function key(name) { return String(name).toLowerCase().replace(/[^a-z0-9]+/g, ""); }
  function matches(name, typed) {  /* "bath" finds "bathroom"; "room" finds "living room"; "bath room" too */
    if (!typed) { return true; }
    var words = name.split(/[\s()]+/);
    for (var i = 0; i < words.length; i++) { if (words[i] && words[i].indexOf(typed) === 0) { return true; } }
    return key(name).indexOf(key(typed)) === 0;
  }
  function suggestions(typed) {
    var known = [], rooms = [], seen = {}, i, name;
    for (i = 0; i < state.labels.length; i++) {
      name = spoken(state.labels[i]);
      seen[key(name)] = true;
      if (matches(name, typed)) { known.push(name); }
    }
    var pool = typed ? state.rooms : state.common, later = [];
    for (i = 0; i < pool.length; i++) {  /* those that start with what is typed first, then a later word */
      if (seen[key(pool[i])] || !matches(pool[i], typed)) { continue; }
      seen[key(pool[i])] = true;
      (key(pool[i]).indexOf(key(typed)) === 0 ? rooms : later).push(pool[i]);
    }
    return { known: known, rooms: rooms.concat(later).slice(0, 8) };
  }
  function chipGroup(box, head, names, cls) {
    if (!names.length) { return; }
    box.appendChild(el("p", "chiphead", head));
    for (var i = 0; i < names.length; i++) {
      var chip = el("button", "chip " + cls, names[i]);
      chip.type = "button";
      chip.setAttribute("data-name", names[i]);
      chip.disabled = state.unreachable || state.settling !== null;
      chip.onclick = function () { answer(this.getAttribute("data-name")); };
      box.appendChild(chip);
    }
  }
  function drawChips() {
    var box = $("chips"), typed = $("name").value.toLowerCase().replace(/^\s+|\s+$/g, "").replace(/\s+/g, " ");
    var found = suggestions(typed);
    clear(box);
    chipGroup(box, "Places I know", found.known, "known");
    chipGroup(box, typed ? "Room types" : "Or tap a room type", found.rooms, "room");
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
        hint.textContent = "If you send \u201c" + spoken(data.label) + "\u201d, it is a new place to the robot.";
      });
    }, 200);
  }

  /* -- the end of the session: how it ended, and what was done ------------------------------- */
  var ENDINGS = {
    finished: ["The tour is finished", "The robot visited every place of the tour. Thank you for your answers."],
    ended: ["The session has ended", "It was ended at the robot before another place."],
    interrupted: ["The session was interrupted", "It was stopped at the robot (Ctrl-C) before the end of the tour. " +
      "Everything learned so far is saved; running it again goes on from here."],
    lost: ["The robot's connection was lost", "Everything learned so far is saved; running it again goes on from here."],
    failed: ["The session stopped on an error", "Everything learned so far is saved; the robot's terminal says what went wrong."]
  };
  function plural(n, one, many) { return n + " " + (n === 1 ? one : many); }
  function seen(v) {
    if (v.right === null || v.right === undefined) { return "not guessed"; }
    var taken = v.prediction === "unknown" ? "a place it did not know" : "a " + spoken(v.prediction);
    if (v.new) { return v.right ? "new to the robot, and it said so" : "new, but it took it for " + taken; }
    return v.right ? "recognised" : "not recognised: it took it for " + taken;
  }
  function drawSummary(s) {
    state.summary = s;
    if (!s) { drawQuestion(); return; }
    var ending = ENDINGS[s.outcome] || ENDINGS.ended;
    $("endtitle").textContent = ending[0];
    $("endnote").textContent = ending[1];
    var figures = $("figures"), visits = $("visits");
    clear(figures);
    clear(visits);
    var rows = [["Places visited", String(s.places)], ["Questions asked", String(s.questions)],
      ["Norms learned", s.norms_new + (s.norms !== s.norms_new ? " (" + s.norms + " known in all)" : "")],
      ["Recognised right", s.guessed ? s.recognised + " of " + plural(s.guessed, "place", "places") : "no guesses yet"]];
    for (var i = 0; i < rows.length; i++) {
      var li = el("li");
      li.appendChild(el("span", "fig-name", rows[i][0]));
      li.appendChild(el("b", "fig-value", rows[i][1]));
      figures.appendChild(li);
    }
    for (var d = 0; d < (s.disagreements || []).length; d++) {  /* people who contradict each other (issue 28) */
      figures.appendChild(el("li", "disagree", s.disagreements[d]));
    }
    for (var k = 0; k < (s.visits || []).length; k++) {
      var v = s.visits[k], item = el("li", v.right === false ? "wrong" : (v.right ? "right" : null));
      item.appendChild(el("b", null, v.label ? spoken(v.label) : placeName(v.location)));
      item.appendChild(el("span", "mark", v.right === false ? " \u2717" : (v.right ? " \u2713" : "")));
      item.appendChild(document.createTextNode(" \u00b7 " + seen(v)));
      visits.appendChild(item);
    }
    if (s.earlier) { visits.appendChild(el("li", "earlier", "and " + plural(s.earlier, "earlier place", "earlier places"))); }
    show($("summary"), true);
    if (state.decisions) { drawDecisions(state.decisions); }
    drawQuestion();
  }

  /* -- the rest of the view ------------------------------------------------------------------ */
  function drawPlace(loc) {
    state.location = loc;
    if (!loc) { return; }
    var text = placeName(loc.id);
    if (loc.label) { text += " \u00b7 " + spoken(loc.label) + (loc.new ? " (new)" : ""); }
    else if (loc.prediction && loc.prediction !== "unknown") { text += " \u00b7 looks like: " + spoken(loc.prediction); }
    else if (!loc.prediction) { text += " \u00b7 looking around"; }
    $("place").textContent = text;
    $("place").title = loc.id;
    if (state.table) { drawTable(); }
    if (state.decisions) { drawDecisions(state.decisions); }
    drawQuestion();
  }
  var STATUS_WORDS = { allowed: "allowed", required: "required", blocked: "not allowed", uncertain: "not sure" };
  function drawDecisions(d) {
    var list = $("decisions"), here = state.location && state.location.id;
    state.decisions = d;
    clear(list);
    var earlier = !!(d && d.location && here && d.location !== here);  /* kept while the robot moves on */
    var moving = earlier && !state.summary;  /* after the end it is simply the last place's */
    var kind = d && d.context && placeName(d.location).indexOf(spoken(d.context)) < 0 ? " (" + spoken(d.context) + ")" : "";
    $("decided").textContent = !d || !d.location ? "What I decided here"
      : (earlier ? "What I decided at the last place, " : "What I decided at ") + placeName(d.location) + kind;
    $("decidednote").textContent = moving ? "The robot has moved on: these are the last place's decisions, " +
      "until it decides at this one." : "";
    show($("decidednote"), moving);
    if (!d || !d.items || !d.items.length) { list.appendChild(el("li", "empty", "None yet: the robot decides after its questions.")); return; }
    for (var i = 0; i < d.items.length; i++) {
      var it = d.items[i], li = el("li");
      li.setAttribute("data-action", it.action);
      li.setAttribute("data-status", it.status);
      li.appendChild(el("span", "badge " + it.status, STATUS_WORDS[it.status] || it.status));
      li.appendChild(el("span", "act", actionWords(it)));
      li.appendChild(el("span", "does", it.permitted ? "I will do it" : "I won't do it"));
      li.appendChild(el("span", "reason", it.reason));
      if (it.detail) { li.appendChild(el("span", "detail", it.detail)); }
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
  /* a cell in words: "yes" / "no" when more than half the belief says so, else "not sure" */
  function cellWords(cell) {
    if (cell.bel === null || cell.bel === undefined) { return "not asked"; }
    var word = cell.bel > 0.5 ? "yes" : (cell.pl < 0.5 ? "no" : "not sure");
    return word + (cell.inherited ? " *" : "") + (cell.prior ? " ~" : "");
  }
  function drawTable() {
    var t = state.table && state.table.operators && state.table.operators[state.op];
    var table = $("table"), here = state.location && state.location.label;
    clear(table);
    var more = $("legend-more"), n = (t && t.more) || 0;
    /* the table shows the latest places and this one: how many others there are (said too where
       none of those has a norm yet: the robot may know norms of the others) */
    more.textContent = n > 0 ? "The latest places only: I know " + n + " more (normbot kb show lists them all)." : "";
    show(more, n > 0);
    if (!t || !t.contexts.length) {
      var body = el("tbody"), row = el("tr");
      row.appendChild(el("td", "empty", n > 0 ? "Nothing learned at the latest places yet." : "Nothing learned yet."));
      body.appendChild(row);
      table.appendChild(body);
      show($("legend-prior"), false);
      return;
    }
    var head = el("thead"), hr = el("tr");
    hr.appendChild(el("th", "act-name", "May I\u2026"));
    for (var c = 0; c < t.contexts.length; c++) { hr.appendChild(el("th", null, spoken(t.contexts[c]))); }
    head.appendChild(hr);
    table.appendChild(head);
    var tbody = el("tbody"), priors = {};
    for (var r = 0; r < t.rows.length; r++) {
      var tr = el("tr");
      tr.appendChild(el("th", "act-name", actionWords(t.rows[r])));
      for (var k = 0; k < t.rows[r].cells.length; k++) {
        var cell = t.rows[r].cells[k], td = el("td", cell.bel === null ? "none" : null,
          state.numbers ? cell.text : cellWords(cell));
        td.setAttribute("data-context", t.contexts[k]);
        td.setAttribute("data-action", t.rows[r].action);
        if (cell.bel !== null) { td.style.backgroundColor = colour(state.op, cell.bel, cell.pl); }
        if (t.contexts[k] === here) { td.className += " here"; }
        if (cell.prior) {
          td.title = "A guess for a new place, " + cell.prior + ": nobody told me here yet";
          priors[t.contexts[k]] = cell.prior;
        }
        tr.appendChild(td);
      }
      tbody.appendChild(tr);
    }
    table.appendChild(tbody);
    /* where each new place's guesses come from, in words under the table */
    var legend = $("legend-prior"), said = [];
    for (var place in priors) { said.push(spoken(place) + ": " + priors[place]); }
    legend.textContent = said.length ? "~: a guess for a new place from the places it resembles, until someone " +
      "answers there (" + said.join("; ") + ")." : "";
    show(legend, said.length > 0);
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
      if (p.prediction_right !== null && p.prediction_right !== undefined) {  /* told apart by shape, not colour alone */
        box.appendChild(svg("text", { x: px - 4, y: 14, "class": p.prediction_right ? "mark right" : "mark wrong" },
          p.prediction_right ? "\u2713" : "\u2717"));
      }
      if (n <= 12 || i % Math.ceil(n / 12) === 0) { box.appendChild(svg("text", { x: px - 3, y: B + 13 }, String(i + 1))); }
    }
    box.insertBefore(svg("path", { "class": "line", d: path }), box.firstChild);
  }
  var frameLoading = false, framePending = null;
  /* the camera shows only this place's frames: none of the last place under "looking around" */
  function drawFrameShown() {
    var f = state.frame, loc = state.location, img = $("frame");
    var mine = !!(f && (!f.place || !loc || !loc.id || f.place === loc.id));
    show(img, mine && !!img.getAttribute("src"));
    show($("noframe"), !(mine && img.getAttribute("src")));
    $("noframe").textContent = f && !mine ? "No camera picture of this place yet." : "No camera picture yet.";
  }
  function drawFrame(f) {
    state.frame = f;
    if (!f) { drawFrameShown(); return; }
    if (frameLoading) { framePending = f; return; }
    frameLoading = true;
    var img = $("frame");
    img.onload = img.onerror = function () {
      frameLoading = false;
      drawFrameShown();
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
  /* -- "forget the last place": a wrong name taken back, after a confirmation (issue 32) ------- */
  function drawForget(f) {
    state.forget = f;
    var ready = !!(f && f.offered && f.ready && !state.ended && !state.gone);
    if (!ready || (f && state.forgetAsk !== f.place)) { state.forgetAsk = null; }
    var asking = ready && state.forgetAsk === f.place;
    var button = $("forget");
    button.textContent = ready ? "Forget " + placeName(f.place) : "Forget the last place";
    show(button, ready && !asking);
    show($("forgetask"), asking);
    $("forgetq").textContent = asking ? "Forget " + placeName(f.place) + (f.label ? " (told: " + spoken(f.label) + ")" : "") +
      "? Its answers are withdrawn and the robot unlearns what it saw there. Nothing is deleted: it can be undone." : "";
    $("forgetyes").disabled = $("forgetno").disabled = state.forgetSending || state.unreachable;
    var note = $("forgetnote");
    if (f && f.forgotten) {
      note.textContent = "Forgotten: " + placeName(f.place) + ". Its answers are withdrawn and the robot no longer " +
        "counts what it saw there (correction " + f.forgotten + "; normbot kb undo " + f.forgotten + " takes it back).";
    } else { note.textContent = state.forgetError || ""; }
    show(note, !!note.textContent);
  }
  function askForget() {
    var f = state.forget;
    if (!f || !f.ready) { return; }
    state.forgetAsk = f.place;
    state.forgetError = null;
    drawForget(f);
    $("forgetq").focus();
  }
  function keepPlace() {
    state.forgetAsk = null;
    drawForget(state.forget);
    if (!$("forget").classList.contains("hidden")) { $("forget").focus(); }
  }
  function forgetPlace() {
    var f = state.forget;
    if (!f || state.forgetSending || state.forgetAsk !== f.place) { return; }  /* a double tap sends once */
    state.forgetSending = true;
    drawForget(f);
    request("POST", "api/forget", { place: f.place, confirm: true }, function (status, data) {
      state.forgetSending = false;
      state.forgetAsk = null;
      state.forgetError = status === 200 ? null : (data && data.error) || "Not forgotten: the robot cannot be reached.";
      drawForget(state.forget);
      $("forgetnote").focus();
    });
  }
  function setConn(text, cls) { var c = $("conn"); c.textContent = text; c.className = "conn " + cls; }

  var draw = {
    session: function (s) {
      if (s && state.session && s.id && s.id !== state.session) { newSession(); }  /* restarted on this address */
      state.session = s && s.id;
      if (s && s.state === "ended") { end(); }
    },
    question: setQuestion,
    status: function (s) {
      state.prompt = s && s.prompt && s.text ? s.text : null;
      $("status").textContent = s && s.text && !s.prompt ? "Robot: " + s.text : "";
      drawQuestion();
    },
    rooms: function (r) { state.rooms = (r && r.rooms) || state.rooms; },
    location: drawPlace,
    frame: drawFrame,
    decisions: drawDecisions,
    table: function (t) { state.table = t; drawTable(); },
    curve: drawCurve,
    log: drawLog,
    summary: drawSummary,
    forget: drawForget
  };

  /* -- the connection: live, lost (retried with back-off), ended, or an earlier session's --- */
  var source = null, retryTimer = null, tickTimer = null, backoff = 1000, retryAt = 0;
  var MAX_BACKOFF = 15000;
  function banner(text) {
    $("bannertext").textContent = text || "";
    show($("banner"), !!text);
  }
  function stopRetrying() {
    if (retryTimer) { window.clearTimeout(retryTimer); retryTimer = null; }
    if (tickTimer) { window.clearInterval(tickTimer); tickTimer = null; }
  }
  function end() {
    state.ended = true;
    state.unreachable = false;
    stopRetrying();
    banner(null);
    if (source) { source.close(); source = null; }
    setConn("session ended", "ended");
    drawQuestion();
    drawForget(state.forget);  /* nothing more can be forgotten here */
  }
  function newSession() {  /* the robot's program started again on this address (no token): start afresh */
    state.ended = false;
    state.summary = null;
    state.question = null;
    show($("summary"), false);
  }
  function gone() {  /* token mode: the address is refused now, so a new session has its own */
    state.gone = true;
    state.unreachable = false;
    stopRetrying();
    banner(null);
    if (source) { source.close(); source = null; }
    setConn("old address", "ended");
    drawQuestion();
    drawForget(state.forget);
  }
  function lost() {  /* the robot cannot be reached: buttons off, a banner, a retry after a growing wait */
    if (state.ended || state.gone) { return; }
    if (source) { source.close(); source = null; }
    if (!state.unreachable) { state.unreachable = true; drawQuestion(); }
    setConn("offline", "off");
    schedule();
  }
  function schedule() {
    stopRetrying();
    retryAt = new Date().getTime() + backoff;
    var tick = function () {
      var left = Math.max(0, Math.ceil((retryAt - new Date().getTime()) / 1000));
      banner("The robot cannot be reached. Trying again in " + left + " s\u2026");
    };
    tick();
    tickTimer = window.setInterval(tick, 1000);
    retryTimer = window.setTimeout(function () { stopRetrying(); banner("The robot cannot be reached. Trying again\u2026"); probe(); }, backoff);
    backoff = Math.min(backoff * 2, MAX_BACKOFF);
  }
  function probe() {  /* why the stream stopped: the robot's program gone, a new session's token, or a blip */
    request("GET", "api/state", null, function (status) {
      if (state.ended || state.gone) { return; }
      if (status === 403 && token) { gone(); return; }
      if (status === 200) { retryTimer = window.setTimeout(connect, 500); return; }
      lost();
    });
  }
  function connect() {
    if (source) { source.close(); }
    var mine = source = new EventSource("api/events" + query);
    mine.onopen = function () {
      if (mine !== source) { return; }
      backoff = 1000;
      stopRetrying();
      banner(null);
      setConn("live", "on");
      if (state.unreachable) { state.unreachable = false; state.failed = null; drawQuestion(); }
    };
    mine.onerror = function () {  /* the page retries itself, with back-off, after asking why */
      if (mine !== source || state.ended || state.gone) { return; }
      mine.close();
      source = null;
      setConn("reconnecting\u2026", "off");
      probe();
    };
    mine.onmessage = function (e) {
      if (mine !== source) { return; }
      var m = JSON.parse(e.data);
      if (m.part === "end") { end(); return; }
      if (draw[m.part]) { draw[m.part](m.data); }
    };
  }
  $("closepage").onclick = function () {  /* the person is done: the robot's program may stop serving the page */
    var button = this;
    button.disabled = true;
    request("POST", "api/close", {}, function (status) {
      if (status === 200) {
        $("over").textContent = "Done: the robot no longer serves this page. You can close this tab.";
        show(button, false);
      } else { button.disabled = false; }
    });
  };
  $("forget").onclick = askForget;
  $("forgetyes").onclick = forgetPlace;
  $("forgetno").onclick = keepPlace;
  $("retry").onclick = function () { backoff = 1000; stopRetrying(); banner("Trying again\u2026"); probe(); };

  var answers = document.querySelectorAll("#yesno button");
  for (var i = 0; i < answers.length; i++) {
    answers[i].onclick = function () { answer(this.getAttribute("data-reply")); };
  }
  $("nameform").onsubmit = function (e) { e.preventDefault(); answer($("name").value.replace(/^\s+|\s+$/g, "")); };
  $("name").oninput = checkName;
  window.addEventListener("resize", function () { drawCurve(lastCurve); });
  var tabs = document.querySelectorAll("#tabs .tab");
  function choose(tab) {
    for (var j = 0; j < tabs.length; j++) {
      var on = tabs[j] === tab;
      tabs[j].className = "tab" + (on ? " on" : "");
      tabs[j].setAttribute("aria-selected", on ? "true" : "false");
      tabs[j].setAttribute("tabindex", on ? "0" : "-1");
    }
    $("tablebox").setAttribute("aria-labelledby", tab.id);
    state.op = tab.getAttribute("data-op");
    drawTable();
  }
  for (var t = 0; t < tabs.length; t++) {
    tabs[t].onclick = function () { choose(this); };
    tabs[t].onkeydown = function (e) {  /* the arrow keys move between tabs (WAI-ARIA tabs) */
      var k = e.keyCode, at = 0;
      if (k !== 37 && k !== 39) { return; }
      for (var j = 0; j < tabs.length; j++) { if (tabs[j] === this) { at = j; } }
      var to = tabs[(at + (k === 39 ? 1 : tabs.length - 1)) % tabs.length];
      choose(to);
      to.focus();
      e.preventDefault();
    };
  }
  var toggles = document.querySelectorAll(".numbers-toggle");
  for (var n = 0; n < toggles.length; n++) {
    toggles[n].onclick = function () {
      state.numbers = !state.numbers;
      for (var j = 0; j < toggles.length; j++) {
        toggles[j].setAttribute("aria-pressed", state.numbers ? "true" : "false");
        toggles[j].textContent = state.numbers ? "Hide the numbers" : "Show the numbers";
      }
      drawQuestion();
      drawTable();
    };
  }
  connect();
}());
