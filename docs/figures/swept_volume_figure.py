#!/usr/bin/env python3
"""Writes swept-volume.svg: the y-z section of both fingers' swept volumes (docs/swept-volume.md).

Numbers are the default gripper (assets/grippers/hironx.json) with a grasp opening of 30 mm.
Run: python3 docs/figures/swept_volume_figure.py > docs/figures/swept-volume.svg
"""

S = 5.0            # px per mm
OX, OZ = 390, 40   # px of (y = 0, z = 30 mm)
Z0 = 30.0

o_p, o_g, t, L, zb, a, m = 60.0, 30.0, 8.0, 45.0, 90.0, 50.0, 2.0
zt = zb + L


def X(y):
    return OX + S * y


def Y(z):
    return OZ + S * (z - Z0)


def rect(y0, y1, z0, z1, **style):
    attrs = " ".join(f'{k.replace("_", "-")}="{v}"' for k, v in style.items())
    return (f'<rect x="{X(min(y0, y1)):.1f}" y="{Y(z0):.1f}" width="{S * abs(y1 - y0):.1f}" '
            f'height="{S * (z1 - z0):.1f}" {attrs}/>')


def text(y, z, s, anchor="start", size=13, **style):
    attrs = " ".join(f'{k.replace("_", "-")}="{v}"' for k, v in style.items())
    return (f'<text x="{X(y):.1f}" y="{Y(z):.1f}" font-size="{size}" text-anchor="{anchor}" '
            f'font-family="sans-serif" {attrs}>{s}</text>')


def line(y0, z0, y1, z1, **style):
    attrs = " ".join(f'{k.replace("_", "-")}="{v}"' for k, v in style.items())
    return f'<line x1="{X(y0):.1f}" y1="{Y(z0):.1f}" x2="{X(y1):.1f}" y2="{Y(z1):.1f}" {attrs}/>'


out = ['<svg xmlns="http://www.w3.org/2000/svg" width="780" height="720" viewBox="0 0 780 720">',
       '<rect width="780" height="720" fill="white"/>',
       '<defs><marker id="a" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" '
       'orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="black"/></marker></defs>']
for s in (1, -1):
    ip, ig, out_ = s * o_p / 2, s * o_g / 2, s * (o_p / 2 + t)
    # margin (inflation) outlines
    out.append(rect(ip - s * m, out_ + s * m, zb - a - m, zt + m, fill="none", stroke="#888",
                    stroke_dasharray="4 3"))
    out.append(rect(ig - s * m, out_ + s * m, zb - m, zt + m, fill="none", stroke="#888",
                    stroke_dasharray="4 3"))
    # closing sweep, approach sweep
    out.append(rect(ig, out_, zb, zt, fill="#f4a261", fill_opacity="0.55", stroke="#c8553d"))
    out.append(rect(ip, out_, zb - a, zt, fill="#2a9d8f", fill_opacity="0.45", stroke="#1d6f65"))
    # the finger at the approach pose and at the grasp
    out.append(rect(ip, out_, zb - a, zt - a, fill="none", stroke="black", stroke_width="2"))
    out.append(rect(ig, ig + s * t, zb, zt, fill="none", stroke="black", stroke_width="2",
                    stroke_dasharray="6 3"))
# the bottom face
out.append(line(-50, zt, 50, zt, stroke="#c8553d", stroke_width="2"))
out.append(text(-50, zt + 5, "bottom: z = z_t (finger tips at the grasp); h(p) = z_t - z", size=12,
                fill="#c8553d"))
# a sample point with d and h
py, pz = 22.0, 112.0
out.append(f'<circle cx="{X(py)}" cy="{Y(pz)}" r="5" fill="crimson"/>')
out.append(text(py + 1.5, pz - 1.5, "p", size=15, fill="crimson"))
out.append(line(py, pz, o_g / 2, pz, stroke="black", marker_end="url(#a)"))
out.append(text((py + o_g / 2) / 2, pz + 4.5, "d(p)", anchor="middle"))
out.append(line(py, pz, py, zt, stroke="black", marker_end="url(#a)"))
out.append(text(py + 1, (pz + zt) / 2 + 1, "h(p)"))
# axes
out.append(line(-72, 36, -72, 52, stroke="black", stroke_width="2", marker_end="url(#a)"))
out.append(text(-70.5, 50, "z (approach)"))
out.append(line(-72, 36, -56, 36, stroke="black", stroke_width="2", marker_end="url(#a)"))
out.append(text(-55, 37, "y (closing)"))
out.append(text(-72, 58, "x = y × z, into the page", size=11, fill="#555"))
out.append(line(0, 32, 0, 142, stroke="#bbb", stroke_dasharray="2 4"))
# legend and numbers
legend = [("#2a9d8f", "approach sweep: |y| in [o_p/2, o_p/2+t], z in [z_b - a, z_t]"),
          ("#f4a261", "closing sweep: |y| in [o_g/2, o_p/2+t], z in [z_b, z_t]")]
for i, (c, s) in enumerate(legend):
    out.append(f'<rect x="20" y="{632 + 20 * i}" width="14" height="12" fill="{c}" fill-opacity="0.6"/>')
    out.append(f'<text x="40" y="{643 + 20 * i}" font-size="12" font-family="sans-serif">{s}</text>')
out.append('<line x1="20" y1="678" x2="34" y2="678" stroke="#888" stroke-dasharray="4 3"/>')
out.append('<text x="40" y="682" font-size="12" font-family="sans-serif">membership: each box inflated '
           'by the margin m = 2 mm; d, h measured to the nominal box, clamped at 0</text>')
out.append('<text x="20" y="702" font-size="12" font-family="sans-serif">black: finger at the approach '
           'pose (solid) and at the grasp (dashed). o_p = 60, o_g = 30, t = 8, length 45, a = 50 mm</text>')
out.append('</svg>')
print("\n".join(out))
