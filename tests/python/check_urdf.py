"""Loads URDF files in yourdfpy, a standard Python URDF parser, and fails on anything it
refuses or warns about (an unknown tag such as <capsule>, a dangling link, a bad value).

Usage: python3 check_urdf.py FILE.urdf...   Prints one line per file; exits 1 if any fails.
"""
import logging
import sys

import yourdfpy


class Collect(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def check(path):
    handler = Collect()
    logging.getLogger().addHandler(handler)
    try:
        robot = yourdfpy.URDF.load(
            path,
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
        if not robot.validate():
            handler.messages.append("validate() returned False")
    except Exception as e:  # the parser's own refusal
        handler.messages.append(f"{type(e).__name__}: {e}")
    finally:
        logging.getLogger().removeHandler(handler)
    return robot_summary(path, handler.messages)


def robot_summary(path, problems):
    if problems:
        print(f"{path}: FAILED: " + "; ".join(problems))
        return False
    print(f"{path}: ok")
    return True


if __name__ == "__main__":
    results = [check(p) for p in sys.argv[1:]]
    sys.exit(0 if results and all(results) else 1)
