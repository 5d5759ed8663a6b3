#!/usr/bin/env python3
"""The shape of the source tree, as issue 15 measures it.

Run from the repository root: `python3 benches/shape.py` (no arguments, no
build). Prints four counts, each with its goal and the items behind it:

  1. files directly under src/ (goal: at most 4);
  2. functions longer than 80 lines (goal: at most 5, none over 120);
  3. library signatures returning `Result<_, String>` (outside src/cli/
     and src/main.rs; goal: 0);
  4. imports of a layer above the importer (layer order machine < analysis
     < study < present < paper < console < cli; src/output.rs a leaf that
     uses nothing of the crate; goal: 0).

Comments, strings and character literals are blanked before anything is
counted, so a doc link or a message naming a module counts for nothing.
A function's length runs from its `fn` line to its closing brace. The same
layer rule is enforced by the test `tests/anacomp/layers.rs`.
"""

import os
import re
import sys

LAYERS = ["machine", "analysis", "study", "present", "paper", "console", "cli"]
LONG = 80


def blank(text):
    """The text with comments, strings and chars blanked, newlines kept."""
    out, i, n = [], 0, len(text)
    spaces = lambda t: "".join("\n" if c == "\n" else " " for c in t)
    ident = lambda c: c.isalnum() or c == "_"
    while i < n:
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append(spaces(text[i:j]))
            i = j
        elif (m := re.match(r'b?r(#*)"', text[i : i + 12])) and (i == 0 or not ident(text[i - 1])):
            end = '"' + m.group(1)
            j = text.find(end, i + len(m.group(0)))
            j = n if j < 0 else j + len(end)
            out.append(spaces(text[i:j]))
            i = j
        elif text[i] == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append('"' + spaces(text[i + 1 : j]) + '"')
            i = j + 1
        elif text[i] == "'" and (m := re.match(r"'(\\.|\\u\{[0-9a-fA-F]+\}|\\x..|[^\\'])'", text[i : i + 12])):
            out.append(" " * len(m.group(0)))
            i += len(m.group(0))
        else:
            out.append(text[i])
            i += 1
    return "".join(out)


def rust_files(root):
    """Every .rs file under root, sorted, with its blanked text."""
    found = []
    for folder, _, names in os.walk(root):
        for name in names:
            if name.endswith(".rs"):
                path = os.path.join(folder, name).replace(os.sep, "/")
                with open(path, encoding="utf-8") as f:
                    found.append((path, blank(f.read())))
    return sorted(found)


def line_of(text, at):
    return text.count("\n", 0, at) + 1


def functions(text):
    """(name, first line, signature, length in lines) of every fn with a body."""
    out = []
    for m in re.finditer(r"\bfn\s+(\w+)", text):
        j, depth = m.end(), 0
        while j < len(text) and not (text[j] in "{;" and depth == 0):
            depth += text[j] in "([<"
            depth -= text[j] in ")]>" and text[j - 1] != "-"
            j += 1
        if j >= len(text) or text[j] == ";":
            continue
        signature = text[m.start() : j]
        k, depth = j, 0
        while k < len(text):
            depth += text[k] == "{"
            depth -= text[k] == "}"
            if depth == 0:
                break
            k += 1
        first = line_of(text, m.start())
        out.append((m.group(1), first, signature, line_of(text, k) - first + 1))
    return out


def string_error(signature):
    """Whether a signature's return type is a `Result<_, String>`."""
    ret = signature.split("->", 1)
    if len(ret) < 2:
        return False
    for m in re.finditer(r"\bResult\s*<", ret[1]):
        depth, args, start = 1, [], m.end()
        for j in range(m.end(), len(ret[1])):
            c = ret[1][j]
            if c in "<([":
                depth += 1
            elif c in ">)]":
                depth -= 1
                if depth == 0:
                    args.append(ret[1][start:j])
                    break
            elif c == "," and depth == 1:
                args.append(ret[1][start:j])
                start = j + 1
        if len(args) == 2 and args[1].strip() == "String":
            return True
    return False


def layer_of(path):
    rest = path[len("src/") :]
    if rest == "main.rs":
        return "cli"
    if rest == "lib.rs":
        return None
    if rest == "output.rs":
        return "output"
    return rest.split("/")[0]


def crate_targets(text):
    """(offset, top-level module) of every `crate::` path, groups opened."""
    out = []
    for m in re.finditer(r"(?<![\w])crate::\s*(\{|\w+)", text):
        if m.group(1) != "{":
            out.append((m.start(), m.group(1)))
            continue
        depth, item_start, j = 0, True, m.end()
        while j < len(text):
            c = text[j]
            if c == "{":
                depth += 1
            elif c == "}":
                if depth == 0:
                    break
                depth -= 1
            elif c == "," and depth == 0:
                item_start = True
            elif item_start and depth == 0 and (c.isalnum() or c == "_"):
                name = re.match(r"\w+", text[j:]).group(0)
                out.append((m.start(), name))
                item_start = False
            j += 1
    return out


def main():
    if not os.path.isfile("Cargo.toml") or not os.path.isdir("src"):
        sys.exit("run from the repository root: python3 benches/shape.py")
    files = rust_files("src")

    top = sorted(n for n in os.listdir("src") if os.path.isfile(os.path.join("src", n)))
    print(f"files directly under src/: {len(top)} (goal: at most 4)")
    for n in top:
        print(f"    src/{n}")

    long = sorted(
        ((n, path, first, name) for path, text in files for name, first, _, n in functions(text) if n > LONG),
        reverse=True,
    )
    over = sum(1 for n, *_ in long if n > 120)
    print(f"functions over {LONG} lines: {len(long)}, over 120: {over} (goal: at most 5, none over 120)")
    for n, path, first, name in long:
        print(f"    {n:4} {path}:{first} {name}")

    strings = [
        (path, first, name)
        for path, text in files
        if not (path == "src/main.rs" or path.startswith("src/cli/"))
        for name, first, signature, _ in functions(text)
        if string_error(signature)
    ]
    print(f"library signatures returning Result<_, String>: {len(strings)} (goal: 0)")
    for path, first, name in strings:
        print(f"    {path}:{first} {name}")

    upward = []
    for path, text in files:
        layer = layer_of(path)
        if layer is None:
            continue
        for at, target in crate_targets(text):
            if layer == "output":
                bad = target != "output"
            else:
                bad = layer in LAYERS and target in LAYERS and LAYERS.index(target) > LAYERS.index(layer)
            if bad:
                upward.append((path, line_of(text, at), layer, target))
    modules = sorted({(p, t) for p, _, _, t in upward})
    print(f"imports of a layer above: {len(upward)} in {len(modules)} module-target pairs (goal: 0)")
    for path, line, layer, target in upward:
        print(f"    {path}:{line} {layer} uses crate::{target}")


if __name__ == "__main__":
    main()
