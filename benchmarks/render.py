"""How fast pecfin draws, against the straightforward way measured in the same run.

    python benchmarks/render.py           # the table
    python benchmarks/render.py --json    # one JSON object

1. RGB frames (what an environment's ``render_mode="rgb_array"`` calls): one
   ``pecfin.app.animate.Renderer`` reused for every state, against a new figure, axes and
   artists per frame (``draw_frame`` on a fresh Figure, then drawing its canvas).
2. Writing an animation: ``Animation.save`` (axes, ticks and titles drawn once into a
   background, frames through the movie writer's ``grab_frame``) against matplotlib's
   ``FuncAnimation.save`` redrawing the whole figure for every frame, both to GIF with Pillow.
"""
import argparse
import json
import os
import tempfile
import time


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--frames", type=int, default=40)
    args = ap.parse_args(argv)
    import numpy as np
    import pecfin
    from pecfin.app import animate as A
    res = pecfin.simulate(pecfin.preset("aim2013"), mode="turn-left", frequency=1.5,
                          duration=4.0)
    idx = np.linspace(0, res.t.size - 1, args.frames).astype(int)
    out = {}

    r = A.Renderer(res.model, 480, 480)
    r(res.state[0], res.t[0])
    t0 = time.perf_counter()
    for i in idx:
        r(res.state[i], res.t[i])
    out["rgb_reused_ms"] = 1e3 * (time.perf_counter() - t0) / idx.size
    t0 = time.perf_counter()
    for i in idx:
        fig = A.agg_figure(figsize=(4.8, 4.8), dpi=100)
        ax = fig.add_axes((0, 0, 1, 1))
        ax.set_axis_off()
        A.draw_frame(ax, res.model, res.state[i], res.t[i])
        fig.canvas.draw()
        np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    out["rgb_fresh_figure_ms"] = 1e3 * (time.perf_counter() - t0) / idx.size

    fps = max(1, args.frames // 4)
    with tempfile.TemporaryDirectory() as tmp:
        anim = A.Animation(res, fps=fps)
        t0 = time.perf_counter()
        anim.save(os.path.join(tmp, "a.gif"))
        out["gif_pecfin_ms_per_frame"] = 1e3 * (time.perf_counter() - t0) / len(anim)
        plain = A.Animation(res, fps=fps)
        from matplotlib import animation as manim
        # the straightforward way: the same artists, the figure as laid out at first,
        # every frame drawn whole (undo the frozen background)
        for bg in list(plain.fig.artists):
            bg.remove()
        for ax in plain.fig.axes:
            ax.set_axis_on()
        for a in plain._static:
            a.set_visible(True)
        t0 = time.perf_counter()
        manim.FuncAnimation(plain.fig, plain.draw, frames=len(plain), cache_frame_data=False
                            ).save(os.path.join(tmp, "b.gif"), writer=manim.PillowWriter(fps=fps),
                                   dpi=plain.dpi)
        out["gif_funcanimation_ms_per_frame"] = 1e3 * (time.perf_counter() - t0) / len(plain)
    out["frames"] = int(idx.size)
    out["load_1min"] = os.getloadavg()[0]
    if args.json:
        print(json.dumps(out))
        return
    print(f"RGB frame 480x480, Renderer reused : {out['rgb_reused_ms']:.1f} ms")
    print(f"RGB frame, a new figure per frame  : {out['rgb_fresh_figure_ms']:.1f} ms "
          f"({out['rgb_fresh_figure_ms'] / out['rgb_reused_ms']:.1f}x slower)")
    print(f"GIF, Animation.save                : {out['gif_pecfin_ms_per_frame']:.0f} ms/frame")
    print(f"GIF, FuncAnimation full redraws    : {out['gif_funcanimation_ms_per_frame']:.0f} "
          f"ms/frame ({out['gif_funcanimation_ms_per_frame'] / out['gif_pecfin_ms_per_frame']:.1f}"
          "x slower)")
    print(f"(load average {out['load_1min']:.1f})")


if __name__ == "__main__":
    main()
