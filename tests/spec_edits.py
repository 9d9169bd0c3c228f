"""``--set spec.*`` overrides of the shipped Grasp Box spec, for tests that change a weight."""

#: The sequence skills of grasp_box.yaml, under Grasp Box's competition.
SEQUENCE_SKILLS = ("Frontal", "Top", "Slide-and-Grasp")

#: ``gate_children: true`` in the three sequence skills: their primitives get the skill's
#: activation times their neuron's output.
GATED = [f"spec.skills.{skill}.gate_children=true" for skill in SEQUENCE_SKILLS]

#: w_p = 0 in every activation dynamics: no prediction error inhibits anything.
WITHOUT_PREDICTION_ERROR = [f"spec.skills.{skill}.w_p=0"
                            for skill in ("Grasp-Box", *SEQUENCE_SKILLS)]

#: Grasp Box's w_c = 0: the predictor runs, but nothing listens.
WITHOUT_COST_INHIBITION = ["spec.skills.Grasp-Box.w_c=0"]

#: Fingers-Close's prediction error disabled: neither its position error, nor a drop of the
#: grasping force, nor (no load_error_scale) a lost load can raise p.
_CLOSE = "spec.primitives.Fingers-Close.parts.0.primitive"
WITHOUT_CLOSE_PREDICTION_ERROR = [
    f"{_CLOSE}.load_error_scale=null",
    f"{_CLOSE}.force_error_fraction=1.0e+9",
    f"{_CLOSE}.prediction.error_scale=1.0e+9",
]
