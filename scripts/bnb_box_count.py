# Box count of lipschitz.rs's branch_and_bound for a bound that never moves and a target of 0
# (every open box split each round), by its rules: Š_8's boxes, longest edge first (strict >),
# halves at the midpoint 0.5·(lo + hi), a half kept when Σlo ≤ 1 ≤ Σhi, stop at the (w+1)-th check.
import math, itertools, sys
def grid(m, d):
    if d == 1: yield (m,); return
    for k in range(m, -1, -1):
        for rest in grid(m - k, d - 1): yield (k,) + rest
def box_around(p, m):
    out = []
    for x in p:
        c = round(x * m)
        out.append((max(math.nextafter((c - 1) / m, -math.inf), 0.0), min(math.nextafter((c + 1) / m, math.inf), 1.0)))
    return out
def meets(bx):
    lo = 0.0; hi = 0.0
    for a, b in bx: lo += a
    for a, b in bx: hi += b
    return not (lo > 1.0 or hi < 1.0)
def count(d, w, m=8, max_boxes=200000):
    pts = [tuple(k / m for k in g) for g in grid(m, d)]
    # Rust's g.point(r): k/m per coordinate
    open_ = [box_around(p, m) for p in pts]
    boxes = len(open_); checks = 0
    while boxes < max_boxes:
        checks += 1
        if checks > w: break       # the bound never moves: stops at the (w+1)-th check
        new = []
        for bx in open_:
            k = 0; best = -1.0
            for i, (a, b) in enumerate(bx):
                if b - a > best: k, best = i, b - a
            mid = 0.5 * (bx[k][0] + bx[k][1])
            for half in [(bx[k][0], mid), (mid, bx[k][1])]:
                c = list(bx); c[k] = half
                if meets(c): new.append(c); boxes += 1
        open_ = new
    return boxes
for d in (2, 3):
    print(d, {w: count(d, w) for w in sorted({2 * d, 2 + d, 1})})
