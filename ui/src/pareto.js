// The sequence level's Pareto front: its four objectives (all minimised) in parallel
// coordinates, one line per front member, the chosen order drawn on top.
const SVG = "http://www.w3.org/2000/svg";
const AXES = ["difficulty", "efficiency", "priority", "allocation"];

function el(name, attrs, parent) {
  const n = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) n.setAttribute(k, String(v));
  if (parent) parent.append(n);
  return n;
}

export function paretoPlot(front, chosen) {
  const W = 300;
  const H = 160;
  const pad = { l: 24, r: 24, t: 14, b: 30 };
  const svg = el("svg", {
    viewBox: `0 0 ${W} ${H}`,
    class: "pareto",
    id: "pareto",
    role: "img",
    "aria-label": `Pareto front of the sequence level: ${front.length} orders over ${AXES.join(", ")} (lower is better)`,
  });
  const lo = AXES.map((a) => Math.min(...front.map((m) => m.objectives[a]), chosen ? chosen[a] : Infinity));
  const hi = AXES.map((a) => Math.max(...front.map((m) => m.objectives[a]), chosen ? chosen[a] : -Infinity));
  const x = (i) => pad.l + (i * (W - pad.l - pad.r)) / (AXES.length - 1);
  const y = (i, v) => {
    const span = hi[i] - lo[i];
    const f = span > 1e-12 ? (v - lo[i]) / span : 0.5;
    return pad.t + f * (H - pad.t - pad.b);
  };
  AXES.forEach((a, i) => {
    el("line", { x1: x(i), x2: x(i), y1: pad.t, y2: H - pad.b, class: "pareto-axis" }, svg);
    const t = el("text", { x: x(i), y: H - pad.b + 14, "text-anchor": "middle", class: "pareto-label" }, svg);
    t.textContent = a;
    const v = el("text", { x: x(i), y: H - 4, "text-anchor": "middle", class: "pareto-range" }, svg);
    v.textContent = Number.isFinite(lo[i]) ? `${lo[i].toFixed(2)}–${hi[i].toFixed(2)}` : "";
  });
  const line = (obj, cls) => {
    const pts = AXES.map((a, i) => `${x(i)},${y(i, obj[a])}`).join(" ");
    el("polyline", { points: pts, class: cls }, svg);
  };
  for (const m of front) line(m.objectives, "pareto-member");
  if (chosen) line(chosen, "pareto-chosen");
  if (!front.length) {
    const t = el("text", { x: W / 2, y: H / 2, "text-anchor": "middle", class: "pareto-label" }, svg);
    t.textContent = "no front recorded";
  }
  return svg;
}
