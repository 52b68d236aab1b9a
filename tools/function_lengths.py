#!/usr/bin/env python3
"""Lines per function and per file of C++ sources, and the limits the project keeps.

Finds function bodies by their braces: at namespace or class scope, a `{` whose declaration has a
parameter list opens a function (a lambda or a block inside one belongs to it). A function's length
runs from its declaration's first line to its closing brace. Comments and string literals are blanked
first, so braces in them do not count, and so are preprocessor lines.

usage: function_lengths.py [--max-function N] [--max-file N] [--list K] PATH...
  PATH: files or folders (*.cpp, *.hpp, *.h; a folder's data/ subfolders are left out). Exit 1 when a function or a file is over its limit,
  with one line per offence; --list K prints the K longest functions.
"""
import argparse
import pathlib
import re
import sys

SCOPE_WORDS = re.compile(r"\b(namespace|class|struct|union|enum)\b")


def blank(text):
    """Comments and string/char literals replaced by spaces (newlines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:j]))
            i = j
        elif c == "R" and text.startswith('R"', i) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            if m:
                end = text.find(")" + m.group(1) + '"', i)
                end = n if end < 0 else end + len(m.group(1)) + 2
                out.append("".join(ch if ch == "\n" else " " for ch in text[i:end]))
                i = end
                continue
            out.append(c)
            i += 1
        elif c in "\"'":
            if c == "'" and i > 0 and text[i - 1].isalnum() and i + 1 < n and text[i + 1].isalnum():
                out.append(c)  # digit separator 1'000
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            out.append(c + " " * (min(j, n) - i - 1) + (c if j < n else ""))
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path):
    text = blank(path.read_text(encoding="utf-8", errors="replace"))
    # Preprocessor lines (#if defined(...), #define f(x) ...) are not declarations.
    text = re.sub(r"(?m)^[ \t]*#(?:[^\n]*\\\n)*[^\n]*$", lambda m: re.sub(r"[^\n]", " ", m.group(0)), text)
    found = []
    stack = []  # 'scope' or ('function', name, start_line)
    header_start = 0
    line = 1
    header_line = 1
    for i, c in enumerate(text):
        if c == "\n":
            line += 1
            continue
        in_function = any(isinstance(s, tuple) for s in stack)
        if c in ";}" and not in_function:
            if c == "}" and stack:
                stack.pop()
            header_start = i + 1
            header_line = line
            continue
        if c == "{":
            if in_function:
                stack.append("block")
                continue
            header = text[header_start:i]
            stripped = header.strip()
            first = line - header[len(header) - len(header.lstrip()):].count("\n") if stripped else line
            first = header_line + header[: len(header) - len(header.lstrip())].count("\n")
            if SCOPE_WORDS.search(stripped.split("(")[0]) or stripped.startswith("extern") or "(" not in stripped \
                    or re.search(r"=\s*$", stripped):
                stack.append("scope")
            else:
                name = re.sub(r"\s+", " ", stripped.split("(")[0]).split(" ")[-1]
                stack.append(("function", name, first))
            header_start = i + 1
            header_line = line
            continue
        if c == "}" and in_function:
            top = stack.pop()
            if isinstance(top, tuple):
                found.append((line - top[2] + 1, top[1], top[2]))
                header_start = i + 1
                header_line = line
    return found


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-function", type=int, default=100)
    ap.add_argument("--max-file", type=int, default=800)
    ap.add_argument("--list", type=int, default=0)
    ap.add_argument("paths", nargs="+")
    args = ap.parse_args()
    files = []
    for p in map(pathlib.Path, args.paths):
        # A folder's data/ holds test inputs, not the project's code.
        files += sorted(f for f in p.rglob("*") if f.suffix in (".cpp", ".hpp", ".h")
                        and "data" not in f.relative_to(p).parts[:-1]) if p.is_dir() else [p]
    problems, everything = [], []
    for f in files:
        n = f.read_text(encoding="utf-8", errors="replace").count("\n")
        if n > args.max_file:
            problems.append(f"{f}: {n} lines (at most {args.max_file})")
        for length, name, start in functions(f):
            everything.append((length, f"{f}:{start}", name))
            if length > args.max_function:
                problems.append(f"{f}:{start}: {name} is {length} lines (at most {args.max_function})")
    for length, where, name in sorted(everything, reverse=True)[: args.list]:
        print(f"{length:5d}  {where}  {name}")
    for p in problems:
        print(p)
    if problems:
        print(f"{len(problems)} file(s) or function(s) over the limits")
        return 1
    print(f"{len(files)} files, {len(everything)} functions: none over {args.max_function} lines, no file over {args.max_file}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
