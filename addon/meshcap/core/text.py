"""Wording shared by the add-on's messages."""


def count(n, one, many=None):
    """`n` with its noun in the right number: '1 frame', '0 frames', '3 vertices'. `many` is
    the plural when it is not `one` + 's'."""
    n = int(n)
    return f"{n} {one if n == 1 else many or one + 's'}"


# The core's advice names the CLI; in Blender the same step is an operator.
_ADVICE = (
    ("'meshcap calib convert calibration.json fitted.json --fit-frames .' in the capture folder",
     "Convert Calibration (Capture panel) with Fit to Frames"),
    (" (then use fitted.json as calibration.json)", ""),
    ("--t-conf", "T_CONF"),
    ("--t-sil", "TR_SIL"),  # the Tracking panel's fraction, as --t-sil is
    ("(Align Scan in Blender, --align auto with meshcap run)", "(Align Scan)"),
)


def in_blender_terms(message):
    """A core message with its command-line advice in the add-on's words."""
    message = str(message)
    for cli, blender in _ADVICE:
        message = message.replace(cli, blender)
    return message
