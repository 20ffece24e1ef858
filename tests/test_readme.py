"""The README's "What a run prints" block is what the program prints (scripts/readme_run.py)."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def load_script():
    spec = importlib.util.spec_from_file_location("readme_run", ROOT / "scripts/readme_run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_run_block_is_the_programs_output():
    script = load_script()
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start, end = script.readme_block(text)
    shown, printed = text[start:end], script.run_output()
    assert shown.startswith("    $ swarmphys run square9 --headless --report out.json\n")
    assert len(printed.splitlines()) == len(shown.splitlines()) == 11
    assert script.without_timing(shown) == script.without_timing(printed), (
        "README is stale: python scripts/readme_run.py --write")


def test_only_the_speed_numbers_are_ignored():
    script = load_script()
    a = "    speed                      3,906 steps/s (0.18 s wall)\n"
    b = "    speed                      12 steps/s (60.00 s wall)\n"
    assert script.without_timing(a) == script.without_timing(b)
    assert script.without_timing("    steps   719 (end: stall)\n") != script.without_timing(
        "    steps   718 (end: stall)\n")
    assert script.without_timing(a) != script.without_timing(a.replace("speed", "sped"))
