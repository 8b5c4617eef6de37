// The interactive Gantt chart (SVG): one bar per schedule task, hover shows it, click or
// Enter selects it, the playhead follows the playback time.
const SVG = "http://www.w3.org/2000/svg";
const ORDER = ["Operator", "Arm1+Arm2", "ExternalAxis_S2", "Arm1_S1", "Arm1_S3", "Arm2_S1", "Arm2_S3"];
const LABEL_W = 120;
const ROW_H = 26;
const AXIS_H = 24;

function el(name, attrs = {}, parent = null) {
  const node = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, String(v));
  if (parent) parent.append(node);
  return node;
}

function niceStep(span) {
  const raw = span / 8;
  const p = 10 ** Math.floor(Math.log10(raw));
  return [1, 2, 5, 10].map((m) => m * p).find((s) => s >= raw) || raw;
}

export function describe(task) {
  const dur = task.end_s - task.start_s;
  return `${task.name} — ${task.kind.replace("_", " ")} on ${task.resource}, ` +
    `${task.start_s.toFixed(1)}–${task.end_s.toFixed(1)} s (${dur.toFixed(1)} s)`;
}

export class Gantt {
  constructor(container, { onSelect, onSeek } = {}) {
    this.container = container;
    this.onSelect = onSelect || (() => {});
    this.onSeek = onSeek || (() => {});
    this.tooltip = document.createElement("div");
    this.tooltip.className = "tooltip";
    this.tooltip.setAttribute("role", "tooltip");
    this.tooltip.id = "gantt-tooltip";
    this.tooltip.hidden = true;
    this.bars = new Map();
    this.selectedId = null;
    this.resizer = new ResizeObserver(() => this.schedule && this.render(this.schedule));
    this.resizer.observe(container);
  }

  dispose() {
    this.resizer.disconnect();
  }

  render(schedule) {
    this.schedule = schedule;
    const tasks = [...schedule.tasks].sort((a, b) => a.start_s - b.start_s || a.id.localeCompare(b.id));
    const rows = [...new Set(tasks.map((t) => t.resource))].sort(
      (a, b) => (ORDER.indexOf(a) + 100 * (ORDER.indexOf(a) < 0)) - (ORDER.indexOf(b) + 100 * (ORDER.indexOf(b) < 0)) || a.localeCompare(b),
    );
    const width = Math.max(this.container.clientWidth, 400);
    const height = AXIS_H + rows.length * ROW_H + 6;
    const span = Math.max(schedule.makespan_s, 1e-6);
    const x = (t) => LABEL_W + (t / span) * (width - LABEL_W - 12);
    this.x = x;
    const svg = el("svg", {
      width,
      height,
      viewBox: `0 0 ${width} ${height}`,
      class: "gantt",
      role: "group",
      "aria-label": `Schedule: ${tasks.length} tasks, makespan ${schedule.makespan_s.toFixed(1)} s`,
    });
    const axis = el("g", { class: "axis" }, svg);
    const step = niceStep(span);
    for (let t = 0; t <= span + 1e-9; t += step) {
      el("line", { x1: x(t), x2: x(t), y1: AXIS_H - 4, y2: height, class: "tick" }, axis);
      const label = el("text", { x: x(t), y: AXIS_H - 8, "text-anchor": "middle" }, axis);
      label.textContent = `${Math.round(t)} s`;
    }
    const hit = el("rect", { x: LABEL_W, y: 0, width: width - LABEL_W, height: AXIS_H, class: "seek" }, svg);
    hit.addEventListener("click", (e) => {
      const r = svg.getBoundingClientRect();
      const t = ((e.clientX - r.left - LABEL_W) / (width - LABEL_W - 12)) * span;
      this.onSeek(Math.min(Math.max(t, 0), span));
    });
    rows.forEach((res, i) => {
      const y = AXIS_H + i * ROW_H;
      el("rect", { x: 0, y, width, height: ROW_H, class: i % 2 ? "row odd" : "row" }, svg);
      const label = el("text", { x: 8, y: y + ROW_H / 2 + 4, class: "row-label" }, svg);
      label.textContent = res;
    });
    this.bars.clear();
    const order = [];
    for (const task of tasks) {
      const y = AXIS_H + rows.indexOf(task.resource) * ROW_H + 4;
      const w = Math.max(x(task.end_s) - x(task.start_s), 2);
      const bar = el(
        "rect",
        {
          x: x(task.start_s),
          y,
          width: w,
          height: ROW_H - 8,
          rx: 2,
          class: `gantt-bar kind-${task.kind}`,
          tabindex: 0,
          role: "button",
          "aria-label": describe(task),
          "aria-describedby": "gantt-tooltip",
          "data-task": task.id,
          "data-step": task.job,
          "data-part": task.name,
        },
        svg,
      );
      bar.addEventListener("mouseenter", (e) => this.showTip(task, e));
      bar.addEventListener("mousemove", (e) => this.showTip(task, e));
      bar.addEventListener("mouseleave", () => this.hideTip());
      bar.addEventListener("focus", () => this.showTip(task, null, bar));
      bar.addEventListener("blur", () => this.hideTip());
      bar.addEventListener("click", () => this.onSelect(task));
      bar.addEventListener("keydown", (e) => {
        const i = order.indexOf(bar);
        if (e.key === "Enter" || e.key === " ") {
          e.preventDefault();
          this.onSelect(task);
        } else if (e.key === "ArrowRight" || e.key === "ArrowLeft") {
          e.preventDefault();
          const next = order[i + (e.key === "ArrowRight" ? 1 : -1)];
          if (next) next.focus();
        }
      });
      order.push(bar);
      this.bars.set(task.id, bar);
    }
    this.playhead = el("line", { x1: x(0), x2: x(0), y1: 0, y2: height, class: "playhead" }, svg);
    this.container.replaceChildren(svg, this.tooltip);
    if (this.selectedId) this.select(this.selectedId);
    if (this.time !== undefined) this.setTime(this.time);
  }

  showTip(task, event, bar) {
    this.tooltip.textContent = describe(task);
    this.tooltip.hidden = false;
    const box = this.container.getBoundingClientRect();
    let left;
    let top;
    if (event) {
      left = event.clientX - box.left + 12;
      top = event.clientY - box.top - 34;
    } else {
      const r = bar.getBoundingClientRect();
      left = r.left - box.left;
      top = r.top - box.top - 30;
    }
    this.tooltip.style.left = `${Math.min(left, box.width - 260)}px`;
    this.tooltip.style.top = `${top}px`;
  }

  hideTip() {
    this.tooltip.hidden = true;
  }

  select(id) {
    for (const bar of this.bars.values()) bar.classList.remove("selected");
    this.selectedId = id;
    const bar = this.bars.get(id);
    if (bar) bar.classList.add("selected");
  }

  setTime(t) {
    this.time = t;
    if (!this.playhead) return;
    const px = this.x(t);
    this.playhead.setAttribute("x1", px);
    this.playhead.setAttribute("x2", px);
    for (const [id, bar] of this.bars) {
      const task = this.schedule.tasks.find((k) => k.id === id);
      bar.classList.toggle("active", task.start_s <= t && t < task.end_s);
    }
  }
}
