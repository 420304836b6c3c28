"""report.html's interactive objective-space view: the best gaits and the paper's Table 1 on
the axes of Fig. 2a-c as inline SVG, and a few lines of vanilla JavaScript that name the
hovered or clicked gait and play its clip (offline: no external resources)."""

import html
import json
import math

import numpy as np

from mjx_gait.opt.scalarize import OBJECTIVE_LABELS, OBJECTIVES, paper_rows

#: The interactive view's panels: (x objective, y objective, title), the paper's Fig. 2a-c axes.
SPACE_PANELS = (("vibration", "velocity", "Fig. 2a axes: velocity vs vibration"),
                ("wsm", "vibration", "Fig. 2b axes: vibration vs WSM"),
                ("wsm", "velocity", "Fig. 2c axes: velocity vs WSM"))
_PANEL_W, _PANEL_H, _MARGIN = 360, 280, 46

_SPACE_SCRIPT = """
(function () {
  var data = JSON.parse(document.getElementById('gait-data').textContent);
  var space = document.getElementById('space');
  var label = document.getElementById('sel-name');
  var clip = document.getElementById('sel-clip');
  function select(name) {
    var g = data[name];
    if (!g) { return; }
    space.setAttribute('data-selected', name);
    document.querySelectorAll('#space .pt').forEach(function (e) {
      e.classList.toggle('on', e.getAttribute('data-name') === name);
    });
    label.textContent = g.caption;
    if (!clip) { return; }
    if (g.clip) { clip.src = g.clip; clip.hidden = false; }
    else { clip.removeAttribute('src'); clip.hidden = true; }
  }
  document.querySelectorAll('#space .pt').forEach(function (e) {
    var name = e.getAttribute('data-name');
    e.addEventListener('click', function () { select(name); });
    e.addEventListener('mouseenter', function () { select(name); });
  });
  // report.html#select=T2 clicks T2's point on load (a link to a gait; the browser test)
  var m = location.hash.match(/^#select=(.+)$/);
  if (m) {
    var want = decodeURIComponent(m[1]);
    var pts = document.querySelectorAll('#space .pt');
    for (var i = 0; i < pts.length; i++) {
      if (pts[i].getAttribute('data-name') === want) {
        pts[i].dispatchEvent(new MouseEvent('click', {bubbles: true}));
        break;
      }
    }
  }
})();
"""


def _axis(values):
    """(lo, hi, log) of an axis through `values` (log when positive and spanning > 10x)."""
    v = np.asarray([x for x in values if math.isfinite(x)], np.float64)
    if len(v) == 0:
        return 0.0, 1.0, False
    log = bool(np.all(v > 0) and v.max() / v.min() > 10)
    if log:
        v = np.log10(v)
    lo, hi = float(v.min()), float(v.max())
    pad = 0.08 * (hi - lo) if hi > lo else 1.0
    return lo - pad, hi + pad, log


def _panel_svg(rows, paper, x_key, y_key, title, colours):
    """One projection as an SVG <g>: our points (circles) and the paper's (hollow squares),
    each with a <title> and data-name, the axes labelled with their ranges."""
    def values(key, i):
        ours = [r[key] for r in rows]
        theirs = [paper[r["name"]].objectives[i] for r in rows if r["name"] in paper]
        return ours + [float(t) for t in theirs]
    ix, iy = OBJECTIVES.index(x_key), OBJECTIVES.index(y_key)
    (x0, x1, xlog), (y0, y1, ylog) = _axis(values(x_key, ix)), _axis(values(y_key, iy))
    m, w, h = _MARGIN, _PANEL_W - _MARGIN - 10, _PANEL_H - _MARGIN - 24

    def px(v, lo, hi, log, span):
        v = math.log10(v) if log else v
        return (v - lo) / (hi - lo) * span

    def fmt(v, log):
        return f"{10 ** v:.3g}" if log else f"{v:.3g}"

    out = [f"<text x='{m}' y='14' class='ttl'>{html.escape(title)}</text>",
           f"<rect x='{m}' y='24' width='{w}' height='{h}' class='frame'/>",
           f"<text x='{m}' y='{24 + h + 14}' class='tick'>{fmt(x0, xlog)}</text>",
           f"<text x='{m + w}' y='{24 + h + 14}' class='tick' text-anchor='end'>"
           f"{fmt(x1, xlog)}</text>",
           f"<text x='{m + w / 2}' y='{24 + h + 30}' class='lbl' text-anchor='middle'>"
           f"{html.escape(OBJECTIVE_LABELS[x_key])}{' [log]' if xlog else ''}</text>",
           f"<text x='{m - 4}' y='{24 + h}' class='tick' text-anchor='end'>{fmt(y0, ylog)}</text>",
           f"<text x='{m - 4}' y='34' class='tick' text-anchor='end'>{fmt(y1, ylog)}</text>",
           f"<text transform='translate(12 {24 + h / 2}) rotate(-90)' class='lbl' "
           f"text-anchor='middle'>{html.escape(OBJECTIVE_LABELS[y_key])}"
           f"{' [log]' if ylog else ''}</text>"]
    for r in rows:
        name, colour = r["name"], colours[r["name"]]
        attr = f"class='pt' data-name='{html.escape(name, quote=True)}'"
        p = paper.get(name)
        if p is not None and all(math.isfinite(float(v)) for v in p.objectives):
            qx = m + px(float(p.objectives[ix]), x0, x1, xlog, w)
            qy = 24 + h - px(float(p.objectives[iy]), y0, y1, ylog, h)
            out.append(f"<rect {attr} x='{qx - 4:.1f}' y='{qy - 4:.1f}' width='8' height='8' "
                       f"fill='none' stroke='{colour}'><title>{html.escape(name)} (paper)"
                       "</title></rect>")
        if math.isfinite(r[x_key]) and math.isfinite(r[y_key]):
            cx = m + px(r[x_key], x0, x1, xlog, w)
            cy = 24 + h - px(r[y_key], y0, y1, ylog, h)
            out.append(f"<circle {attr} cx='{cx:.1f}' cy='{cy:.1f}' r='5' fill='{colour}'>"
                       f"<title>{html.escape(name)} (ours)</title></circle>")
    return "\n".join(out)


def objective_space(rows, clips, captions):
    """The interactive objective-space view (the body of report.html's "Objective space"):
    three projections as inline SVG, a panel naming the selected gait and playing its clip,
    and the few lines of script that select."""
    if not rows:
        return ""
    paper = paper_rows()
    palette = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
               "#7f7f7f", "#bcbd22", "#17becf"]
    colours = {r["name"]: palette[i % len(palette)] for i, r in enumerate(rows)}
    panels = [f"<g transform='translate({k * _PANEL_W} 0)'>"
              + _panel_svg(rows, paper, *spec, colours) + "</g>"
              for k, spec in enumerate(SPACE_PANELS)]
    data = {r["name"]: {"clip": clips.get(r["name"]), "caption": captions[r["name"]]}
            for r in rows}
    return "\n".join([
        "<p class='note'>Our best gait of each weight vector (dots) and the paper's Table 1 "
        "(squares), on the axes of Fig. 2a-c. Hover or click a point: it is named below"
        + (" and its clip plays." if clips else ".") + "</p>",
        f"<div id='space-view'><svg id='space' width='{len(SPACE_PANELS) * _PANEL_W}' "
        f"height='{_PANEL_H}' role='img' aria-label='objective space'>",
        *panels, "</svg>",
        "<div id='sel'><p id='sel-name' class='note'>No gait selected.</p>"
        + ("<img id='sel-clip' alt='clip of the selected gait' hidden>" if clips else "")
        + "</div></div>",
        "<script type='application/json' id='gait-data'>"
        + json.dumps(data).replace("</", "<\\/") + "</script>",
        f"<script>{_SPACE_SCRIPT}</script>",
    ])
