import subprocess
import sys


def test_carve_imports_without_rendering_code():
    code = ("import sys, carve; bad = [m for m in ('pyrender', 'OpenGL', 'matplotlib') "
            "if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
