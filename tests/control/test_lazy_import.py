"""The base install and the server never import the learning stack (torch, SB3, gymnasium)."""

import subprocess
import sys

CODE = """
import sys
import control.apf, control.consensus, control.learn.evaluate, control.learn.mission
import server.cli
server.cli.build_parser()
loaded = {'torch', 'stable_baselines3', 'gymnasium'} & set(sys.modules)
assert not loaded, loaded
"""


def test_the_cli_and_the_numpy_controllers_load_no_torch():
    subprocess.run([sys.executable, "-c", CODE], check=True)
