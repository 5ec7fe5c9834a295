"""Mitsuba imported from several threads at once (a server traces a product's visibility and
renders jobs from worker threads): every thread gets the whole module.  Without the package's
import lock, 6-7 of 8 threads were handed Mitsuba's half-made module (``AttributeError: module
'mitsuba' has no attribute 'variant'``); a fresh process, since this one may have imported it."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def test_threads_importing_mitsuba_at_once_each_get_the_whole_module():
    code = textwrap.dedent("""
        import threading
        from showroom.render.mitsuba.variants import import_mitsuba
        errors = []
        def one():
            try:
                import_mitsuba().variant
            except Exception as exc:
                errors.append(repr(exc))
        threads = [threading.Thread(target=one) for _ in range(8)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        print(len(errors), errors[:1])
    """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split()[0] == "0", done.stdout
