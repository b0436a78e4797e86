"""FAKE planner utilities: the two output templates some of EmbodiedBench's clients append, as placeholders."""

template = "\nFAKE output template (vision).\n"
template_lang = "FAKE output template (language only).\n"
