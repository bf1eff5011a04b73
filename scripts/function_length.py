#!/usr/bin/env python3
"""Lists the C++ functions longer than a limit, and fails on those without a reason.

The project's rule: no function over 100 lines without a reason written at its top. A
function's length is the number of lines from its opening brace to its closing one, both
included. A reason is a comment containing "long function:" in the comment lines right above
the function's first line or right after its opening brace, e.g.

    // long function: one flat table of every option, in the order of --help

Functions are found by counting braces in the text with its comments, string and character
literals and preprocessor lines blanked out: a brace opened at namespace or class scope
after a parameter list (with a constructor's initialiser list, trailing qualifiers or a
trailing return type) is a function body; lambdas and blocks inside a function count as
part of it. Lambdas assigned at namespace scope are functions of their own.

  scripts/function_length.py                  check src/ apps/ include/ (exit 1 on a long
                                              function without a reason)
  scripts/function_length.py --list           also list every long function, with or
                                              without a reason
  scripts/function_length.py [--list] FILE... only these files
  --limit N                                   another limit (default 100)
  scripts/function_length.py --self-test      the checker on made-up code
"""

import argparse
import bisect
import os
import pathlib
import re
import subprocess
import sys

LIMIT = 100
DIRS = ["src", "apps", "include"]
# Files left out of the check, each with the reason. Matched against the path from the
# project root.
EXCLUDED: set = set()
SUFFIXES = (".cpp", ".hpp", ".h", ".cc")
REASON = re.compile(r"long function:", re.IGNORECASE)


def blank(text):
    """The text with comments, literals and preprocessor lines replaced by spaces (newlines
    kept, so that offsets and line numbers stay those of the file)."""
    out = list(text)
    n = len(text)
    i = 0
    line_start = True  # only whitespace since the last newline

    def wipe(a, b):
        for k in range(a, b):
            if out[k] != "\n":
                out[k] = " "

    while i < n:
        c = text[i]
        if c == "\n":
            line_start = True
            i += 1
            continue
        if line_start and c == "#":
            # a preprocessor line, with its continuations
            j = i
            while j < n:
                if text[j] == "\n" and text[j - 1] != "\\":
                    break
                j += 1
            wipe(i, j)
            i = j
            continue
        if not c.isspace():
            line_start = False
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            wipe(i, j)
            i = j
            continue
        if text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            wipe(i, j)
            i = j
            continue
        if c == '"':
            # a raw string: R"delim( ... )delim", the R possibly after u8, u, U or L
            m = re.search(r"(?:u8|u|U|L)?R$", text[max(0, i - 3) : i])
            if m and (i - len(m.group(0)) == 0 or not is_ident(text[i - len(m.group(0)) - 1])):
                d = re.match(r'"([^()\\\s]{0,16})\(', text[i:])
                if d:
                    end = text.find(")" + d.group(1) + '"', i)
                    j = n if end < 0 else end + len(d.group(1)) + 2
                    wipe(i, j)
                    i = j
                    continue
            j = skip_quoted(text, i, '"')
            wipe(i, j)
            i = j
            continue
        if c == "'":
            # a digit separator (1'000) or a character literal
            k = i - 1
            while k >= 0 and (is_ident(text[k]) or text[k] == "'"):
                k -= 1
            if k + 1 < i and text[k + 1].isdigit():
                i += 1
                continue
            j = skip_quoted(text, i, "'")
            wipe(i, j)
            i = j
            continue
        i += 1
    return "".join(out)


def is_ident(c):
    return c.isalnum() or c == "_"


def skip_quoted(text, i, quote):
    """The offset after the literal that starts at text[i] (a quote)."""
    j = i + 1
    while j < len(text):
        if text[j] == "\\":
            j += 2
            continue
        if text[j] == quote or text[j] == "\n":
            return j + 1
        j += 1
    return j


TYPE_HEAD = re.compile(r"^(?:(?:typedef|export|inline)\s+)*(class|struct|union|enum|namespace|extern)\b")
CLASS_NAME = re.compile(r"^(?:class|struct|union)\s+(?:\[\[[^\]]*\]\]\s*)?(?:alignas\s*\([^)]*\)\s*)?([\w:]+)")
ACCESS = re.compile(r"^\s*(?:public|private|protected)\s*:(?!:)\s*")
TEMPLATE = re.compile(r"^\s*template\s*<")
CTOR_COLON = re.compile(r"\s*(?:noexcept\s*)?:(?!:)")
TRAILING = re.compile(
    r"^(?:\s*(?:const|volatile|noexcept|override|final|mutable|constexpr|try|&&|&)(?!\w))*"
    r"\s*(?:->.*)?\s*(?:requires(?!\w).*)?$",
    re.DOTALL,
)


def strip_template(head):
    """head without a leading template<...> (nested angle brackets counted)."""
    while True:
        m = TEMPLATE.match(head)
        if not m:
            return head
        depth = 0
        for k in range(m.end() - 1, len(head)):
            if head[k] == "<":
                depth += 1
            elif head[k] == ">":
                depth -= 1
                if depth == 0:
                    head = head[k + 1 :]
                    break
        else:
            return head


def strip_access(head):
    while True:
        m = ACCESS.match(head)
        if not m:
            return head
        head = head[m.end() :]


def paren_groups(head):
    """(start, end) of each parenthesised group at depth 0 of head."""
    groups = []
    depth = 0
    start = 0
    for k, c in enumerate(head):
        if c == "(":
            if depth == 0:
                start = k
            depth += 1
        elif c == ")":
            depth -= 1
            if depth == 0:
                groups.append((start, k + 1))
    return groups


def ctor_init_colon(head):
    """The offset of the ':' that starts a constructor's initialiser list (after the
    parameter list, noexcept possibly between), or -1."""
    groups = paren_groups(head)
    if not groups:
        return -1
    m = CTOR_COLON.match(head, groups[0][1])
    return m.end() - 1 if m else -1


def classify(head):
    """What a brace opened at namespace or class scope after head starts: "scope" (the body
    of a namespace, class, enum, extern block), "function", or "other" (an initialiser)."""
    h = strip_access(strip_template(strip_access(head))).strip()
    h = re.sub(r"^(?:\[\[[^\]]*\]\]\s*)+", "", h)
    if TYPE_HEAD.match(h) and not re.match(r"^(?:struct|class|enum)\s+[\w:]+\s+[\w:~]+\s*\(", h):
        return "scope"
    if h.endswith("=") or h == "":
        return "other"
    if ctor_init_colon(h) >= 0 and (h.endswith(")") or h.endswith("}")):
        return "function"
    groups = paren_groups(h)
    if groups and TRAILING.match(h[groups[-1][1] :]):
        # not a call in an initialiser: "T x = f(a) {" does not exist, "= [](a) {" does
        eq = re.search(r"(?<![=!<>])=(?!=)", h[: groups[0][0]])
        if eq and not re.search(r"\[[^\]]*\]\s*$", h[: groups[-1][0]]) and "operator" not in h:
            return "other"
        return "function"
    return "other"


def function_name(head):
    h = strip_access(strip_template(strip_access(head))).strip()
    m = re.search(r"\[[^\]]*\]\s*\(", h)
    lam = re.search(r"([\w:]+)\s*=\s*(?:\[[^\]]*\])", h)
    if lam:
        return lam.group(1) + " (lambda)"
    if m:
        return "(lambda)"
    m = re.search(r"(operator\s*(?:\(\)|[^\s(]+))\s*\(", h)
    if m:
        pre = re.search(r"([\w:~]*)$", h[: m.start()])
        return (pre.group(1) if pre else "") + m.group(1)
    groups = paren_groups(h)
    if not groups:
        return "?"
    m = re.search(r"([\w:~<>,\s]*?[\w~][\w:~]*)\s*$", h[: groups[0][0]])
    name = m.group(1) if m else "?"
    return re.sub(r"\s+", "", name.split()[-1] if name.split() else name)


def functions(text):
    """(name, first line of the head, line of '{', line of '}') of every function of text."""
    code = blank(text)
    starts = [0] + [m.end() for m in re.finditer("\n", code)]  # offset of each line

    def line_of(offset):
        return bisect.bisect_right(starts, offset)

    found = []
    # each open brace: (kind, offset, head start)
    stack = []
    names = []  # the class name of each open brace that is a class body, else None
    head_start = 0  # where the text before the next brace at scope level starts
    inner = 0  # open braces that are not a namespace's, class's or enum's body
    for i, c in enumerate(code):
        if c not in "{};":
            continue
        in_scope = inner == 0
        if c == "{":
            if in_scope:
                head = code[head_start:i]
                prev = head.rstrip()[-1:] if head.strip() else ""
                h = strip_access(strip_template(strip_access(head))).strip()
                if (is_ident(prev) or prev == ">") and ctor_init_colon(h) >= 0 and not TYPE_HEAD.match(h):
                    # a member's brace initialiser in a constructor's initialiser list
                    stack.append(("init", i, head_start))
                    names.append(None)
                    inner += 1
                    continue
                kind = classify(head)
                stack.append((kind, i, head_start))
                inner += kind != "scope"
                m = CLASS_NAME.match(h) if kind == "scope" else None
                names.append(m.group(1) if m else None)
                if kind == "scope":
                    head_start = i + 1
            else:
                stack.append(("inner", i, head_start))
                names.append(None)
                inner += 1
        elif c == "}":
            if not stack:
                continue
            kind, open_at, start = stack.pop()
            names.pop()
            inner -= kind != "scope"
            if kind == "init":
                continue  # the constructor's head goes on
            if inner == 0:
                if kind == "function":
                    head = code[start:open_at]
                    first = start + (len(head) - len(head.lstrip()))
                    name = "::".join([n for n in names if n] + [function_name(head)])
                    found.append((name, line_of(first), line_of(open_at), line_of(i)))
                head_start = i + 1
        elif c == ";" and in_scope:
            head_start = i + 1
    return found


def is_comment(line):
    s = line.strip()
    return s.startswith("//") or s.startswith("/*") or s.startswith("*")


def has_reason(lines, head_line, open_line):
    """Whether a "long function:" comment is in the comment lines right above the function's
    first line or right after the line of its opening brace."""
    k = head_line - 2  # the line above the head, 0-based
    while k >= 0 and is_comment(lines[k]):
        if REASON.search(lines[k]):
            return True
        k -= 1
    k = open_line  # the line after the brace, 0-based
    while k < len(lines) and is_comment(lines[k]):
        if REASON.search(lines[k]):
            return True
        k += 1
    return False


def tracked_files(root):
    """The C++ files of DIRS: those git tracks, or (outside a git checkout) those on disk."""
    try:
        out = subprocess.run(["git", "ls-files", *DIRS], cwd=root, check=True,
                             capture_output=True, text=True).stdout.split("\n")
    except (OSError, subprocess.CalledProcessError):
        out = []
        for d in DIRS:
            for dirpath, _, names in os.walk(root / d):
                out += [str((pathlib.Path(dirpath) / n).relative_to(root)) for n in names]
        out.sort()
    return [f for f in out if f.endswith(SUFFIXES) and f not in EXCLUDED]


def check(label, text, limit, show_all):
    """The long functions of one file without a reason (each printed; with show_all, those
    with one too)."""
    lines = text.split("\n")
    bad = 0
    for name, head_line, open_line, close_line in functions(text):
        length = close_line - open_line + 1
        if length <= limit:
            continue
        reason = has_reason(lines, head_line, open_line)
        if show_all or not reason:
            mark = "ok (reason given)" if reason else "NO REASON"
            print(f"{label}:{head_line}: {name}: {length} lines: {mark}")
        bad += not reason
    return bad


def self_test():
    """The checker on made-up code: what it must find, and what it must not."""
    body = "\n".join(["  x++;"] * 101)
    cases = [  # (code, the long functions without a reason it must find)
        (f"void f() {{\n{body}\n}}\n", ["f"]),
        (f"// long function: a reason\nvoid f() {{\n{body}\n}}\n", []),
        (f"void f() {{\n  // long function: a reason\n{body}\n}}\n", []),
        ("void f() {\n" + "\n".join(["  x++;"] * 98) + "\n}\n", []),  # 100 lines: not over
        ("void f() {\n" + "\n".join(["  x++;"] * 99) + "\n}\n", ["f"]),  # 101 lines
        (f"namespace a {{\nstruct S {{\n  int g() const {{\n{body}\n  }}\n}};\n}}\n", ["S::g"]),
        (f"S::S() : a_{{1}}, b_(2) {{\n{body}\n}}\n", ["S::S"]),
        (f"auto h = [](int y) {{\n{body}\n}};\n", ["h (lambda)"]),
        (f"const int table[] = {{\n{body}\n}};\n", []),
        (f"enum class E {{\n{body}\n}};\n", []),
        (f"template <class T>\nauto k(T t) -> decltype(t) {{\n{body}\n}}\n", ["k"]),
        (f'const char* s = R"x( {{ " )x";\nint n = 1\'000;\nchar c = \'{{\';\n'
         f"#define M {{\nvoid f() {{\n{body}\n}}\n", ["f"]),
        (f"void f() {{\n  auto g = [] {{\n{body}\n  }};\n}}\n", ["f"]),
    ]
    failed = 0
    for k, (code, want) in enumerate(cases):
        got = []
        lines = code.split("\n")
        for name, head_line, open_line, close_line in functions(code):
            if close_line - open_line + 1 > LIMIT and not has_reason(lines, head_line, open_line):
                got.append(name)
        if got != want:
            print(f"function_length self-test case {k}: found {got}, expected {want}", file=sys.stderr)
            failed += 1
    print(f"function_length self-test: {len(cases) - failed}/{len(cases)} cases pass")
    return 1 if failed else 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("files", nargs="*")
    parser.add_argument("--list", action="store_true")
    parser.add_argument("--limit", type=int, default=LIMIT)
    parser.add_argument("--self-test", action="store_true")
    args = parser.parse_args()
    if args.self_test:
        return self_test()
    root = pathlib.Path(__file__).resolve().parent.parent
    if args.files:
        files = [(f, pathlib.Path(f)) for f in args.files]
    else:
        files = [(f, root / f) for f in tracked_files(root)]
    bad = 0
    for label, path in files:
        bad += check(label, path.read_text(encoding="utf-8", errors="replace"), args.limit,
                     args.list)
    if not bad:
        print(f"function_length: {len(files)} files, no function over {args.limit} lines "
              f"without a reason")
    if bad:
        print(f"function_length: {bad} function(s) over {args.limit} lines without a "
              f"'// long function: <reason>' comment at the top: split them, or say why not",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
