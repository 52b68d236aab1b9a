#!/usr/bin/env python3
"""Every error facet passes on keeps its code and where().

Scans C++ sources for `catch (const Error& e)` (or facet::Error) blocks. Inside such a block a throw
may only be `throw;` (the same error) or `throw e.withContext(...)` (context in front, code and
where() kept); a new facet::Error built from the caught one's message (`Error(... e.what() ...)`)
loses them and fails the check. The one reader boundary that maps kInvalidArgument to kInvalidFile,
src/core/file_error.hpp, is the exception and is named here.

usage: check_rewraps.py ROOT   (scans ROOT/src, ROOT/include, ROOT/ros and ROOT/python; exit 1 and one line per offence)
"""
import pathlib
import re
import sys

ALLOWED = {"src/core/file_error.hpp"}
CATCH = re.compile(r"catch\s*\(\s*const\s+(?:facet::)?Error\s*&\s*(\w+)\s*\)\s*\{")


def block_end(text, open_brace):
    depth = 0
    i = open_brace
    while i < len(text):
        c = text[i]
        if c == "{":
            depth += 1
        elif c == "}":
            depth -= 1
            if depth == 0:
                return i
        elif c == '"':  # skip string literals (braces in format strings)
            i += 1
            while i < len(text) and text[i] != '"':
                i += 2 if text[i] == "\\" else 1
        elif text.startswith("//", i):
            i = text.find("\n", i)
            if i < 0:
                return len(text)
        i += 1
    return len(text)


def offences(root):
    found = []
    sites = 0
    for sub in ("src", "include", "ros", "python"):
        for path in sorted((root / sub).rglob("*")):
            if path.suffix not in (".cpp", ".hpp", ".h") or not path.is_file():
                continue
            rel = path.relative_to(root).as_posix()
            text = path.read_text(encoding="utf-8", errors="replace")
            for m in CATCH.finditer(text):
                var = m.group(1)
                end = block_end(text, m.end() - 1)
                body = text[m.end():end]
                line = text.count("\n", 0, m.start()) + 1
                for t in re.finditer(r"\bthrow\b([^;]*);", body):
                    sites += 1
                    expr = t.group(1).strip()
                    if expr == "" or re.match(rf"{var}\s*\.\s*withContext\s*\(", expr):
                        continue
                    if rel in ALLOWED:
                        continue
                    tline = line + body.count("\n", 0, t.start())
                    found.append(f"{rel}:{tline}: a caught facet::Error is thrown on as a new error "
                                 f"(`throw {expr[:60]}`): use `throw;` or `throw {var}.withContext(...)`, "
                                 "which keep its code and where()")
    return found, sites


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    root = pathlib.Path(sys.argv[1])
    found, sites = offences(root)
    for line in found:
        print(line)
    if found:
        print(f"{len(found)} re-wrap(s) lose an error's code or location")
        return 1
    print(f"every re-wrap keeps its error's code and location ({sites} throw(s) in catch blocks checked)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
