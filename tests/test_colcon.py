"""colcon's build of the ament_python package ``choirbot``, without colcon.

colcon builds an ament_python package with ``setup.py egg_info build install`` and passes
setup.cfg's ``[install] install_scripts`` on the command line (colcon_core's
``task/python/build.py``). This runs the same command into a temporary prefix and looks
for the executables the way ``ros2 pkg executables`` / ``ros2 run`` do (ros2pkg's
``get_executable_paths``: the package's prefix from the ament index, then the executable
files in ``<prefix>/lib/<package>``). See docs/colcon.md.
"""

import configparser
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def console_scripts() -> list[str]:
    return sorted(re.findall(r'"(\w+) = [\w.]+:\w+"', (ROOT / "setup.py").read_text()))


def test_setup_cfg_sends_scripts_to_lib_choirbot_only_for_setup_py():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    assert cfg["install"]["install_scripts"] == "$base/lib/choirbot"
    assert cfg["develop"]["script_dir"] == "$base/lib/choirbot"  # colcon build --symlink-install
    # Without a PEP 517 backend declared, an old pip (or one that finds `wheel` installed)
    # would `setup.py develop` for `pip install -e` and obey script_dir too: scripts would
    # land in <venv>/lib/choirbot instead of <venv>/bin.
    assert 'build-backend = "setuptools.build_meta"' in (ROOT / "pyproject.toml").read_text()


def test_colcon_style_install_puts_executables_where_ros2_run_looks(tmp_path):
    # setup.py needs setuptools: a test extra (from Python 3.12 on a venv has none)
    prefix = tmp_path / "install" / "choirbot"
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    subprocess.run(
        [
            sys.executable,
            "setup.py",
            "-q",
            "egg_info",
            "--egg-base",
            str(tmp_path),
            "build",
            "--build-base",
            str(tmp_path / "build"),
            "install",
            "--prefix",
            str(prefix),
            "--record",
            str(tmp_path / "install.log"),
            "--install-scripts",
            cfg["install"]["install_scripts"],
            "--single-version-externally-managed",
            "install_data",
        ],
        cwd=ROOT,
        check=True,
        capture_output=True,
        timeout=120,
    )
    assert not (prefix / "bin").exists()
    assert (prefix / "share" / "choirbot" / "package.xml").is_file()

    # ros2pkg.api.get_executable_paths, against the ament index of this prefix only
    code = (
        "import os; from ament_index_python import get_package_prefix as p; "
        "d = os.path.join(p('choirbot'), 'lib', 'choirbot'); "
        "print(' '.join(sorted(f for f in os.listdir(d) if os.access(os.path.join(d, f), os.X_OK))))"
    )
    env = {**os.environ, "AMENT_PREFIX_PATH": str(prefix)}
    found = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True)
    assert found.stdout.split() == console_scripts()
    assert len(console_scripts()) >= 7

    # an installed executable runs from the prefix's own site-packages
    site = next((prefix / "lib").glob("python3*/site-packages"))
    env["PYTHONPATH"] = str(site)
    out = subprocess.run(
        [str(prefix / "lib" / "choirbot" / "choirbot"), "--help"],
        env=env,
        check=True,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.stdout.startswith("usage: choirbot")
