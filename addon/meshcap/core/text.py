"""Wording shared by the add-on's messages."""

import re


def count(n, one, many=None):
    """`n` with its noun in the right number: '1 frame', '0 frames', '3 vertices'. `many` is
    the plural when it is not `one` + 's'."""
    n = int(n)
    return f"{n} {one if n == 1 else many or one + 's'}"


# The core's advice names the CLI; in Blender the same step is an operator.
_RESIZE_ADVICE = re.compile(
    r"'meshcap calib convert calibration\.json resized\.json --resize (\d+)x(\d+)'")


def in_blender_terms(message):
    """A core message with its command-line advice in the add-on's words."""
    return _RESIZE_ADVICE.sub(r"Convert Calibration (Capture panel) with Resize \1 x \2",
                              str(message))
