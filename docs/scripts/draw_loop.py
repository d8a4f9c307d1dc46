"""Draw the loop of the concepts and landing pages as an SVG: Reference -> PSMC (its sliding mode
controller, the proxy and the PD coupling) -> Plant, the plant's state fed back, and the Monitor
beside the loop reading every signal. Writes docs/assets/loop.svg (or --out PATH); no dependency.

    python docs/scripts/draw_loop.py
"""
from __future__ import annotations

import argparse
from pathlib import Path
from xml.sax.saxutils import escape

OUT = Path(__file__).resolve().parents[1] / "assets" / "loop.svg"
W, H = 900, 330
INK, BLUE, GREEN, GREY = "#1f2937", "#1d4ed8", "#047857", "#6b7280"


def box(x, y, w, h, title, lines=(), colour=INK, fill="#ffffff", dash=False):
    out = [f'<rect x="{x}" y="{y}" width="{w}" height="{h}" rx="8" fill="{fill}" stroke="{colour}" stroke-width="2"'
           + (' stroke-dasharray="6 4"' if dash else "") + "/>",
           f'<text x="{x + w / 2}" y="{y + 22}" text-anchor="middle" font-weight="bold" fill="{colour}">{escape(title)}</text>']
    out += [f'<text x="{x + w / 2}" y="{y + 42 + 17 * i}" text-anchor="middle" font-size="13" fill="{INK}">{escape(t)}</text>'
            for i, t in enumerate(lines)]
    return out


def arrow(points, label="", at=None, colour=INK, dash=False):
    path = " ".join(f"{'M' if i == 0 else 'L'}{x},{y}" for i, (x, y) in enumerate(points))
    out = [f'<path d="{path}" fill="none" stroke="{colour}" stroke-width="1.8" marker-end="url(#head)"'
           + (' stroke-dasharray="4 3"' if dash else "") + "/>"]
    if label:
        lx, ly = at or points[0]
        out.append(f'<text x="{lx}" y="{ly}" font-size="13" fill="{colour}" text-anchor="middle">{escape(label)}</text>')
    return out


def svg():
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {W} {H}" width="{W}" height="{H}" '
             'font-family="system-ui, -apple-system, Segoe UI, Roboto, sans-serif" font-size="15" role="img" '
             'aria-labelledby="loop-title">',
             '<title id="loop-title">The loop: Reference, PSMC with its proxy, Plant, and the Monitor beside them</title>',
             '<defs><marker id="head" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" orient="auto-start-reverse">'
             f'<path d="M0,0 L10,5 L0,10 z" fill="{INK}"/></marker></defs>',
             f'<rect width="{W}" height="{H}" fill="#ffffff"/>']
    parts += box(20, 60, 150, 90, "Reference", ["q_d, q̇_d, q̈_d, q⃛_d", "sine, gap, square"])
    # the PSMC FMU, holding the SMC, the proxy and the coupling
    parts += [f'<rect x="215" y="20" width="430" height="170" rx="10" fill="#eff6ff" stroke="{BLUE}" stroke-width="2"/>',
              f'<text x="430" y="42" text-anchor="middle" font-weight="bold" fill="{BLUE}">PSMC (eqs. 2, 3, 7, 12, 13)</text>']
    parts += box(228, 60, 140, 70, "SMC", ["surface s, law (12)"], colour=BLUE)
    parts += box(390, 60, 90, 70, "proxy", ["mass m_p", "p, ṗ"], colour=BLUE)
    parts += box(502, 60, 130, 70, "PD coupling", ["P(p − q)", "+ D(ṗ − q̇)"], colour=BLUE)
    parts += arrow([(368, 95), (388, 95)], "f_SMC", (379, 148), colour=BLUE)
    parts += arrow([(480, 95), (500, 95)])
    parts += [f'<text x="430" y="176" text-anchor="middle" font-size="13" fill="{BLUE}">the switching acts on the proxy; '
              "the plant feels only the coupling</text>"]
    parts += box(720, 60, 160, 90, "Plant", ["q̈ = f + b·u + d", "RK4 in each step"])
    parts += arrow([(170, 105), (226, 105)], "q_d, …", (198, 98))
    parts += arrow([(645, 105), (718, 105)], "u = f_PD", (682, 98))
    # feedback of the plant's state
    parts += arrow([(800, 150), (800, 215), (298, 215), (298, 132)], "q, q̇ (sampled every h)", (560, 208))
    parts += arrow([(567, 215), (567, 132)])
    # the Monitor beside the loop
    parts += box(300, 245, 420, 70, "Monitor", ["max |e1|, sup |s| after reaching, overshoot,",
                                                 "settling, chattering, the box the state stayed in"],
                 colour=GREEN, fill="#ecfdf5", dash=True)
    parts += arrow([(95, 150), (95, 280), (298, 280)], "q_d", (80, 230), colour=GREEN, dash=True)
    parts += arrow([(860, 150), (860, 280), (722, 280)], "q, u, s", (835, 240), colour=GREEN, dash=True)
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(svg(), encoding="utf-8")
    print(args.out)


if __name__ == "__main__":
    main()
