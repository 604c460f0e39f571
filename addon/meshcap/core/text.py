"""Wording shared by the add-on's messages."""


def count(n, one, many=None):
    """`n` with its noun in the right number: '1 frame', '0 frames', '3 vertices'. `many` is
    the plural when it is not `one` + 's'."""
    n = int(n)
    return f"{n} {one if n == 1 else many or one + 's'}"
