"""Rust source as the checks read it: code without comments and without its tests."""
import os
import re


def code_without_tests(path):
    """A source file's text without comments and without its `#[cfg(test)]` items (a module's block, or an item
    up to its `;`); test files are left out whole."""
    if os.path.basename(path) == "tests.rs" or path.endswith("_tests.rs"):
        return ""
    text = re.sub(r"//[^\n]*", "", open(path, encoding="utf-8").read())
    out, at = [], 0
    while (start := text.find("#[cfg(test)]", at)) >= 0:
        out.append(text[at:start])
        i, depth = start + len("#[cfg(test)]"), 0
        while i < len(text):
            if text[i] == "{":
                depth += 1
            elif text[i] == "}":
                depth -= 1
                if depth == 0:
                    break
            elif text[i] == ";" and depth == 0:
                break
            i += 1
        # The lines it took are kept as blank lines, so later line numbers stay the file's.
        out.append("\n" * text[start:i + 1].count("\n"))
        at = i + 1
    out.append(text[at:])
    return "".join(out)
