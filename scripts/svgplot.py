"""Minimal SVG line plots (no third-party packages): lines with optional shaded bands, log or
linear y axis. Used by the scripts that regenerate results/."""
import math

COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
          "#bcbd22", "#17becf", "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173"]


def _ticks_log(lo, hi):
    a, b = math.floor(math.log10(lo)), math.ceil(math.log10(hi))
    step = max(1, (b - a) // 8)
    return [10.0 ** e for e in range(a, b + 1, step)]


def _ticks_lin(lo, hi, n=6):
    span = hi - lo or 1.0
    raw = span / n
    mag = 10 ** math.floor(math.log10(raw))
    step = min((m * mag for m in (1, 2, 5, 10) if m * mag >= raw), default=raw)
    start = math.ceil(lo / step) * step
    return [start + i * step for i in range(int((hi - start) / step) + 1)]


def line_plot(series, title, xlabel, ylabel, log_y=True, width=1000, height=520):
    """series: list of dicts {label, x, y, lo (optional), hi (optional)}."""
    left, right, top, bottom = 80, 330, 40, 60
    pw, ph = width - left - right, height - top - bottom
    xs = [v for s in series for v in s["x"]]
    ys = [v for s in series for key in ("y", "lo", "hi") for v in s.get(key, []) if v is not None]
    if log_y:
        ys = [v for v in ys if v > 0]
    x0, x1 = min(xs), max(xs)
    y0, y1 = min(ys), max(ys)
    if log_y:
        y0, y1 = 10 ** math.floor(math.log10(y0)), 10 ** math.ceil(math.log10(y1))
    elif y0 == y1:
        y1 = y0 + 1

    def X(v):
        return left + (v - x0) / ((x1 - x0) or 1) * pw

    def Y(v):
        if log_y:
            v = max(v, y0)
            return top + ph - (math.log10(v) - math.log10(y0)) / (math.log10(y1) - math.log10(y0)) * ph
        return top + ph - (v - y0) / (y1 - y0) * ph

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" font-size="12">',
           f'<rect width="{width}" height="{height}" fill="white"/>',
           f'<text x="{left + pw / 2}" y="22" text-anchor="middle" font-size="15">{title}</text>',
           f'<rect x="{left}" y="{top}" width="{pw}" height="{ph}" fill="none" stroke="#444"/>']
    for t in (_ticks_log(y0, y1) if log_y else _ticks_lin(y0, y1)):
        y = Y(t)
        out.append(f'<line x1="{left}" x2="{left + pw}" y1="{y:.1f}" y2="{y:.1f}" stroke="#ddd"/>')
        out.append(f'<text x="{left - 6}" y="{y + 4:.1f}" text-anchor="end">{t:.0e}</text>' if log_y else
                   f'<text x="{left - 6}" y="{y + 4:.1f}" text-anchor="end">{t:g}</text>')
    for t in _ticks_lin(x0, x1):
        x = X(t)
        out.append(f'<line x1="{x:.1f}" x2="{x:.1f}" y1="{top}" y2="{top + ph}" stroke="#eee"/>')
        out.append(f'<text x="{x:.1f}" y="{top + ph + 18}" text-anchor="middle">{t:g}</text>')
    out.append(f'<text x="{left + pw / 2}" y="{height - 15}" text-anchor="middle">{xlabel}</text>')
    out.append(f'<text x="18" y="{top + ph / 2}" text-anchor="middle" transform="rotate(-90 18 {top + ph / 2})">{ylabel}</text>')
    for i, s in enumerate(series):
        color = COLORS[i % len(COLORS)]
        if s.get("lo") and s.get("hi"):
            pts = [f"{X(x):.1f},{Y(v):.1f}" for x, v in zip(s["x"], s["hi"])]
            pts += [f"{X(x):.1f},{Y(v):.1f}" for x, v in reversed(list(zip(s["x"], s["lo"])))]
            out.append(f'<polygon points="{" ".join(pts)}" fill="{color}" fill-opacity="0.15" stroke="none"/>')
        pts = " ".join(f"{X(x):.1f},{Y(v):.1f}" for x, v in zip(s["x"], s["y"]))
        out.append(f'<polyline points="{pts}" fill="none" stroke="{color}" stroke-width="1.8"/>')
        ly = top + 14 + 18 * i
        out.append(f'<line x1="{left + pw + 12}" x2="{left + pw + 36}" y1="{ly}" y2="{ly}" stroke="{color}" stroke-width="3"/>')
        out.append(f'<text x="{left + pw + 42}" y="{ly + 4}">{s["label"]}</text>')
    out.append("</svg>")
    return "\n".join(out)
