"""meshcap.core.text: counts read '1 frame', never '1 frames'."""

from meshcap.core.text import count


def test_one_is_singular_and_every_other_count_plural():
    assert count(1, "frame") == "1 frame"
    assert count(0, "frame") == "0 frames"
    assert count(24, "handle") == "24 handles"


def test_an_irregular_plural_is_given():
    assert count(1, "vertex", "vertices") == "1 vertex"
    assert count(3, "vertex", "vertices") == "3 vertices"
    assert count(2, "trajectory", "trajectories") == "2 trajectories"


def test_numpy_and_float_counts_read_as_integers():
    import numpy as np

    assert count(np.int64(1), "camera") == "1 camera"
    assert count(2.0, "camera") == "2 cameras"


def test_the_core_s_command_line_advice_reads_as_the_add_on_s():
    from meshcap.core.text import in_blender_terms

    message = ("a.png: camera 'cam00': frame 0 is 160x120 but calibration.json says 320x240; the "
               "aspect ratio is the same: if the frames were resized after calibrating, 'meshcap "
               "calib convert calibration.json fitted.json --fit-frames .' in the capture folder "
               "rescales each camera's intrinsics to its frames")
    assert in_blender_terms(message).endswith(
        "if the frames were resized after calibrating, Convert Calibration (Capture panel) with "
        "Fit to Frames rescales each camera's intrinsics to its frames")
    assert in_blender_terms("relaxing --t-conf") == "relaxing T_CONF"
    # --t-sil is the Tracking panel's TR_SIL; --tr-sil (a count) has no panel field.
    assert in_blender_terms("relax --t-conf or --t-sil") == "relax T_CONF or TR_SIL"
    assert in_blender_terms("relaxing --tr-sil") == "relaxing --tr-sil"
    assert in_blender_terms("no advice here") == "no advice here"
