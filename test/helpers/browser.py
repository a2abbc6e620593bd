"""A page rendered in a real headless Chromium, driven over the DevTools protocol (websockets).

``render(url, probe)`` loads the page, waits until the JavaScript expression ``probe`` is
truthy (or times out), and returns how long the load took, the console errors and uncaught
exceptions, the probe's value and a PNG screenshot.
"""
import asyncio
import json
import shutil
import socket
import subprocess
import tempfile
import time
import urllib.request
from base64 import b64decode

# what a plotly page drew, once it says all is drawn: per figure its traces, frames, lines, canvases, box
PROBE = '''(() => {
  if (document.body.dataset.drawn !== 'all') return null;
  return [...document.querySelectorAll('.js-plotly-plot')].map(p => {
    const r = p.getBoundingClientRect();
    return {id: p.id, traces: p.data.length, frames: (p._transitionData._frames || []).length,
            paths: p.querySelectorAll('.scatterlayer path.js-line').length,
            canvases: p.querySelectorAll('canvas').length,
            box: [r.left + window.scrollX, r.top + window.scrollY, r.width, r.height]};
  });
})()'''

CANDIDATES = ('chromium', 'chromium-browser', 'google-chrome', 'google-chrome-stable')


def find_chromium():
    return next((path for path in map(shutil.which, CANDIDATES) if path), None)


def free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _page_socket(port, timeout):
    end = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(f'http://127.0.0.1:{port}/json/list', timeout=2) as r:
                pages = [t for t in json.load(r) if t.get('type') == 'page']
            if pages:
                return pages[0]['webSocketDebuggerUrl']
        except OSError:
            pass
        if time.monotonic() > end:
            raise TimeoutError('chromium did not open its DevTools port')
        time.sleep(0.1)


async def _drive(ws_url, url, probe, width, height, timeout):
    import websockets
    async with websockets.connect(ws_url, max_size=None) as ws:
        ids = iter(range(1, 10 ** 6))
        pending, errors, events = {}, [], asyncio.Queue()

        async def reader():
            async for raw in ws:
                msg = json.loads(raw)
                if 'id' in msg and msg['id'] in pending:
                    pending.pop(msg['id']).set_result(msg)
                else:
                    await events.put(msg)

        task = asyncio.create_task(reader())

        async def call(method, **params):
            n = next(ids)
            pending[n] = asyncio.get_running_loop().create_future()
            await ws.send(json.dumps({'id': n, 'method': method, 'params': params}))
            return (await asyncio.wait_for(pending[n], timeout)).get('result', {})

        loaded = asyncio.Event()

        async def watch():
            while True:
                msg = await events.get()
                method, params = msg.get('method'), msg.get('params', {})
                if method == 'Runtime.consoleAPICalled' and params.get('type') == 'error':
                    errors.append(' '.join(str(a.get('value', a.get('description', ''))) for a in params['args']))
                elif method == 'Runtime.exceptionThrown':
                    errors.append(params['exceptionDetails'].get('exception', {}).get('description', 'exception'))
                elif method == 'Log.entryAdded' and params['entry'].get('level') == 'error':
                    errors.append(params['entry'].get('text', ''))
                elif method == 'Page.loadEventFired':
                    loaded.set()

        watcher = asyncio.create_task(watch())
        try:
            for domain in ('Page', 'Runtime', 'Log'):
                await call(f'{domain}.enable')
            await call('Emulation.setDeviceMetricsOverride', width=width, height=height, deviceScaleFactor=1,
                       mobile=False)
            start = time.monotonic()
            await call('Page.navigate', url=url)
            await asyncio.wait_for(loaded.wait(), timeout)
            value = None
            while time.monotonic() - start < timeout:
                result = await call('Runtime.evaluate', expression=probe, returnByValue=True)
                value = result.get('result', {}).get('value')
                if value:
                    break
                await asyncio.sleep(0.05)
            seconds = time.monotonic() - start
            await asyncio.sleep(0.3)      # the WebGL scene's first frames
            shot = await call('Page.captureScreenshot', format='png', captureBeyondViewport=True)
            return seconds, errors, value, b64decode(shot['data'])
        finally:
            watcher.cancel()
            task.cancel()


def render(browser, url, probe, width=1400, height=3000, timeout=60.0):
    port = free_port()
    with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
        proc = subprocess.Popen([browser, '--headless=new', '--no-sandbox', '--disable-dev-shm-usage',
                                 '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-first-run',
                                 f'--remote-debugging-port={port}', f'--user-data-dir={profile}',
                                 f'--window-size={width},{height}', 'about:blank'],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            return asyncio.run(_drive(_page_socket(port, timeout), url, probe, width, height, timeout))
        finally:
            proc.kill()
            proc.wait(timeout=30)
