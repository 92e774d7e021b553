#!/usr/bin/env python3
"""The house's size rules, measured: functions (lambdas included) over a line limit, source
files over a line limit, include cycles among the project's own headers and sources, and
file-local functions of one name in two source files of a folder.

The unity build (CMakeLists.txt: ENCLOSE_UNITY_BUILD) compiles a target's sources six to a
translation unit, so two files' file-local helpers (in an anonymous namespace, or static)
meet there: of one signature they fail to compile, but of two they overload, and a call
that matched its own file's helper through a conversion silently takes the other file's
exact match (two tests' read_file(std::string) and read_file(path) did). Files are grouped
by folder, which holds the sources of one target (tests/sim those of two: a name unique to
the folder is unique to each).

Usage: tools/house_sizes.py [--max-function N] [--max-file N] [--check] [ROOT]
Prints one line per finding; with --check exits 1 when there is any.

Functions are found from the code's braces, with comments, strings and character literals
removed first: a `{` that follows a parameter list `)` (after any const, noexcept,
override, trailing return type or member initialisers) opens a function body unless the
parenthesis belongs to if/for/while/switch/catch; a lambda (`] (...) {` or `] {`) is one
too. Its length is counted from the line of its name to its closing brace, as a reader
counts it. This is a scanner, not a compiler: macros that hide braces would fool it, and
this project has none.
"""
import argparse
import os
import re
import sys

FOLDERS = ["control", "perception", "render", "sim", "tools"]
SOURCE_EXT = (".cpp", ".hpp", ".h")
CONTROL = {"if", "for", "while", "switch", "catch", "return", "sizeof", "decltype", "alignof", "static_assert"}


def strip_code(text):
    """The text with comments, string and character literals blanked (newlines kept)."""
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
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == 'R' and text.startswith('R"', i) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            if not m:
                out.append(c)
                i += 1
                continue
            end = text.find(")" + m.group(1) + '"', i)
            j = n if end < 0 else end + len(m.group(1)) + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c in "\"'":
            if c == "'" and i > 0 and text[i - 1].isalnum():  # a digit separator: 1'000
                out.append(" ")
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


def matching_open(code, close):
    """Index of the '(' or '{' that the ')' or '}' at `close` closes, or -1."""
    opener = "(" if code[close] == ")" else "{"
    depth = 0
    for k in range(close, -1, -1):
        if code[k] in ")}":
            depth += 1
        elif code[k] in "({":
            depth -= 1
            if depth == 0:
                return k if code[k] == opener else -1
    return -1


def name_before(code, open_paren):
    """The identifier (possibly qualified, an operator) just before a '(' and where it starts."""
    k = open_paren - 1
    while k >= 0 and code[k].isspace():
        k -= 1
    end = k + 1
    while k >= 0 and (code[k].isalnum() or code[k] in "_:~<>=!+-*/[]&|^%"):
        k -= 1
    return code[k + 1:end], k + 1


def previous_char(code, k):
    """The last character before index k that is not white space, and its index."""
    k -= 1
    while k >= 0 and code[k].isspace():
        k -= 1
    return (code[k], k) if k >= 0 else ("", -1)


def body_kind(code, brace):
    """('function' | 'lambda' | None, where its name starts) for the '{' at index `brace`."""
    seg = code[max(0, brace - 400):brace]
    # Lambda without parameters: `] {` or `] mutable {`.
    if re.search(r"\]\s*(mutable\s*)?(->\s*[\w:<>,\s*&]+)?\s*$", seg):
        return "lambda", code.rfind("]", 0, brace)
    # What may sit between a parameter list and its body: qualifiers, a trailing return type.
    m = re.search(r"[)}]\s*(const\s*)?(noexcept\s*)?(override\s*|final\s*)*(mutable\s*)?(->\s*[\w:<>,\s*&]+)?\s*$",
                  seg)
    if not m:
        return None, None
    close = brace - len(seg) + m.start()
    # A constructor's member initialisers (`) : a_(x), b_{y} {`): walk back over each to the
    # parameter list, so that the function is named and measured from its signature.
    while True:
        op = matching_open(code, close)
        if op < 0:
            return None, None
        name, start = name_before(code, op)
        before, at = previous_char(code, start)
        if before == "," and code[op] in "({":
            before, at = previous_char(code, at)
            if before not in ")}":
                break
            close = at
        elif before == ":" and (at == 0 or code[at - 1] != ":"):
            before, at = previous_char(code, at)
            if before != ")":
                break
            close = at
        else:
            break
    if code[close] != ")":
        return None, None
    if name.endswith("]"):
        return "lambda", start
    bare = name.split("::")[-1]
    if not name or bare in CONTROL or not re.match(r"[A-Za-z_~]", bare):
        return None, None
    return "function", start


def line_numbers(code):
    """The 1-based line of each character of `code`."""
    line_of, line = [], 1
    for ch in code:
        line_of.append(line)
        if ch == "\n":
            line += 1
    return line_of


def functions(path):
    code = strip_code(open(path, encoding="utf-8", errors="replace").read())
    line_of = line_numbers(code)
    stack = []
    found = []
    for i, ch in enumerate(code):
        if ch == "{":
            kind, start = body_kind(code, i)
            stack.append((i, kind, start))
        elif ch == "}" and stack:
            _, kind, start = stack.pop()
            if kind:
                name = code[start:code.find("(", start)].strip() if kind == "function" else "lambda"
                found.append((line_of[start], line_of[i], kind, name))
    return found


def file_local_functions(path):
    """{name: line} of the free functions a source file keeps to itself: defined directly in
    an anonymous namespace (not a class's members there), or `static` at namespace scope
    (`static` on the name's own line: a return type on the line before hides it)."""
    code = strip_code(open(path, encoding="utf-8", errors="replace").read())
    line_of = line_numbers(code)
    stack = []  # per open brace: 'anon', 'namespace', 'function', or 'other'
    found = {}
    for i, ch in enumerate(code):
        if ch == "{":
            head = code[max(0, i - 200):i]
            if re.search(r"\bnamespace\s*$", head):
                stack.append("anon")
                continue
            if re.search(r"\bnamespace\s+[\w:]+\s*$", head) or re.search(r'extern\s*$', head):
                stack.append("namespace")
                continue
            kind, start = body_kind(code, i)
            at_namespace_scope = all(k in ("anon", "namespace") for k in stack)
            if kind == "function" and at_namespace_scope:
                name = code[start:code.find("(", start)].strip()
                decl = code[code.rfind("\n", 0, start) + 1:start]
                local = "anon" in stack or re.search(r"\bstatic\b", decl)
                # Upper-case names are macros (gtest's TEST and TEST_P bodies), not functions.
                if local and "::" not in name and not name.startswith("operator") and not name.isupper():
                    found.setdefault(name, line_of[start])
            stack.append("function" if kind else "other")
        elif ch == "}" and stack:
            stack.pop()
    return found


def unity_clashes(root, files):
    """One finding per name that two or more source files of one folder each keep file-local,
    with every FILE:LINE that defines it."""
    by_folder = {}
    for f in files:
        if f.endswith(".cpp"):
            by_folder.setdefault(os.path.dirname(f), []).append(f)
    findings = []
    for folder, sources in sorted(by_folder.items()):
        seen = {}
        for f in sorted(sources):
            for name, line in file_local_functions(f).items():
                seen.setdefault(name, []).append((os.path.relpath(f, root), line))
        for name, where in sorted(seen.items()):
            if len(where) > 1:
                places = ", ".join(f"{r}:{n}" for r, n in where)
                findings.append(f"file-local {name} in {len(where)} files of {os.path.relpath(folder, root)} "
                                f"(one unity batch would overload them): {places}")
    return findings


def project_files(root):
    for folder in FOLDERS:
        for dirpath, dirs, files in os.walk(os.path.join(root, folder)):
            dirs[:] = sorted(d for d in dirs if d not in ("node_modules",))
            for f in sorted(files):
                if f.endswith(SOURCE_EXT):
                    yield os.path.join(dirpath, f)


def include_graph(root, files):
    """Edges between the project's own files by their #include "..." lines."""
    by_suffix = {}
    for f in files:
        rel = os.path.relpath(f, root)
        by_suffix.setdefault(os.path.basename(f), []).append(rel)
    edges = {}
    for f in files:
        rel = os.path.relpath(f, root)
        targets = []
        for inc in re.findall(r'^\s*#\s*include\s*"([^"]+)"', open(f, encoding="utf-8", errors="replace").read(), re.M):
            local = os.path.normpath(os.path.join(os.path.dirname(rel), inc))
            cands = [c for c in by_suffix.get(os.path.basename(inc), []) if c == local or c.endswith(inc)]
            targets.extend(cands[:1])
        edges[rel] = targets
    return edges


def cycles(edges):
    """Include cycles between files, headers and sources alike: a header includes a source's
    header which includes it back, or a private header includes the source that includes it."""
    def node(f):
        # A source and its header (include/enclose/<lib>/x.hpp, src/x.cpp) are one unit.
        return f.split(os.sep)[0] + ":" + os.path.splitext(os.path.basename(f))[0]

    graph = {}
    for f, ts in edges.items():
        a = node(f)
        for t in ts:
            b = node(t)
            if a != b:
                graph.setdefault(a, set()).add(b)
    found, state = [], {}

    def visit(v, path):
        state[v] = 1
        path.append(v)
        for w in sorted(graph.get(v, ())):
            if state.get(w) == 1:
                found.append(path[path.index(w):] + [w])
            elif not state.get(w):
                visit(w, path)
        path.pop()
        state[v] = 2

    for v in sorted(graph):
        if not state.get(v):
            visit(v, [])
    return found


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", default=os.path.join(os.path.dirname(__file__), ".."))
    ap.add_argument("--max-function", type=int, default=100)
    ap.add_argument("--max-file", type=int, default=800)
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    root = os.path.abspath(args.root)
    files = list(project_files(root))
    findings = []
    for f in files:
        rel = os.path.relpath(f, root)
        n = sum(1 for _ in open(f, encoding="utf-8", errors="replace"))
        if n > args.max_file:
            findings.append(f"file {rel}: {n} lines (limit {args.max_file})")
        for first, last, kind, name in functions(f):
            length = last - first + 1
            if length > args.max_function:
                findings.append(f"function {rel}:{first} {name}: {length} lines (limit {args.max_function})")
    for c in cycles(include_graph(root, files)):
        findings.append("include cycle: " + " -> ".join(c))
    tests = [os.path.join(d, f) for d, _, fs in os.walk(os.path.join(root, "tests")) if "node_modules" not in d
             for f in sorted(fs) if f.endswith(".cpp")]
    findings.extend(unity_clashes(root, files + tests))
    for line in findings:
        print(line)
    print(f"house_sizes: {len(files)} files, {len(findings)} findings", file=sys.stderr)
    return 1 if (args.check and findings) else 0


if __name__ == "__main__":
    sys.exit(main())
