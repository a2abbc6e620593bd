"""How fast a run's report.html opens (issue 12: under 2 s offline), and how big it is.

Renders, in headless Chromium (software WebGL, as on a machine without a GPU), the report of a
--rate max bringup of config/paper.yaml, and as the baseline of the same machine and moment a
page holding nothing but plotly.js (what any plotly page costs to open). Prints the median of
5 loads of: the first figure drawn (the page is readable), every figure drawn (the 3D view is
last), and the file's size.

    python bench/report_load.py [--loads 5]
"""
import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / 'test'))
sys.path.insert(0, str(REPO))

from helpers.browser import find_chromium, render  # noqa: E402

FIRST = "document.querySelectorAll('.js-plotly-plot').length >= 1"
ALL = "document.body.dataset.drawn === 'all'"
BARE = "typeof Plotly !== 'undefined'"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--loads', type=int, default=5)
    ap.add_argument('--domain-id', type=int, default=93)
    ns = ap.parse_args()
    chromium = find_chromium()
    if chromium is None:
        raise SystemExit('no chromium (Debian: apt-get install chromium)')
    out = Path(tempfile.mkdtemp(prefix='bench-report-'))
    subprocess.run([sys.executable, '-m', 'uav_dmpc.bringup', str(REPO / 'config' / 'paper.yaml'), '--rate', 'max',
                    '--out', str(out / 'run'), '--no-progress', '--domain-id', str(ns.domain_id)], cwd=REPO,
                   check=True, capture_output=True)
    from plotly.offline import get_plotlyjs
    bare = out / 'plotly_only.html'
    bare.write_text(f'<!DOCTYPE html><html><head><script>{get_plotlyjs()}</script></head><body></body></html>')
    page = out / 'run' / 'report.html'
    times = {name: [] for name in ('plotly.js alone', 'first figure', 'every figure')}
    for _ in range(ns.loads):
        times['plotly.js alone'].append(render(chromium, bare.as_uri(), BARE)[0])
        times['first figure'].append(render(chromium, page.as_uri(), FIRST)[0])
        seconds, errors, done, _ = render(chromium, page.as_uri(), ALL, timeout=120)
        if errors or not done:
            raise SystemExit(f'the report did not draw cleanly: {errors or "timed out"}')
        times['every figure'].append(seconds)
    base = statistics.median(times['plotly.js alone'])
    print(f'report.html of config/paper.yaml (201 ticks, 10 UAVs): {page.stat().st_size / 1e6:.1f} MB; '
          f'median of {ns.loads} loads in headless Chromium (software WebGL):')
    for name, values in times.items():
        m = statistics.median(values)
        print(f'  {name:16} {m:5.2f} s  ({m / base:.2f}x plotly.js alone; '
              f'min {min(values):.2f}, max {max(values):.2f})')


if __name__ == '__main__':
    main()
