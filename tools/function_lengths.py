#!/usr/bin/env python3
"""Check the size limits of docs/architecture.md: no source file over MAX_FILE_LINES lines and no
function (lambdas included) over MAX_FUNCTION_LINES lines.

usage: function_lengths.py [--list] [--allow FILE] DIR...

A function's length is counted from the first line of its declaration (the line after the
statement or block before it) to its closing brace, so a long signature counts too. The scan is
lexical (comments, strings and character literals are blanked, braces are matched); a brace opens
a function body when what precedes it ends in a parameter list, optionally followed by
qualifiers, a trailing return type or a constructor's member initialisers, and the parameter list
does not belong to if/for/while/switch/catch. That is enough for this code base's style, not for
C++ in general.

The allow-list (--allow) names, one a line, `PATH` (a file allowed to be long) or `PATH:NAME`
(a function allowed to be long); `#` starts a comment. Exit status 1 when anything over a limit is
not allowed; an allow-list entry that no longer matches anything over a limit is reported (remove
it, so the list only shrinks) but does not fail, so that a branch splitting a function does not
break the check on a branch that still lists it.
"""
import os
import re
import sys

MAX_FILE_LINES = 600
MAX_FUNCTION_LINES = 80
SOURCE_SUFFIXES = (".cpp", ".hpp", ".h", ".cc", ".inc")
CONTROL_KEYWORDS = {"if", "for", "while", "switch", "catch", "return", "sizeof", "decltype",
                    "alignof", "static_assert", "noexcept"}
QUALIFIERS = re.compile(r"(\s*(const|noexcept|override|final|mutable|volatile|&&|&)\s*)*$")
TRAILING_RETURN = re.compile(r"->\s*[\w:<>,\s\*&]+$")


def blank_comments_and_literals(text):
    """The text with comments, string and character literals replaced by spaces (newlines kept),
    so that braces and parentheses inside them do not count."""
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
        elif c == 'R' and text.startswith('R"', i):
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            if not m:
                out.append(c)
                i += 1
                continue
            end = ")" + m.group(1) + '"'
            j = text.find(end, i + m.end())
            j = n if j < 0 else j + len(end)
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c in "\"'":
            # A digit separator (1'000) is not a character literal.
            if c == "'" and i > 0 and text[i - 1].isalnum() and i + 1 < n and text[i + 1].isalnum():
                out.append(" ")
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


def matching_open(text, close):
    """Index of the bracket that opens the one at `close` (')' or '}'), or -1."""
    pair = {")": "(", "}": "{", "]": "[", ">": "<"}[text[close]]
    depth = 0
    for i in range(close, -1, -1):
        if text[i] == text[close]:
            depth += 1
        elif text[i] == pair:
            depth -= 1
            if depth == 0:
                return i
    return -1


def function_name(head):
    """The name of the function (or 'lambda') whose body the brace after `head` opens, or None
    when the brace opens something else (a block, a class, an initialiser)."""
    h = head.rstrip()
    # Constructor member initialisers: `) : a_(x), b_{y}` -- cut at the ':' after the ')'.
    m = re.search(r"\)\s*(const\s*)?(noexcept\s*)?:(?!:)", h)
    if m and not re.search(r"\?", h[m.end():]):
        h = h[:m.start() + 1]
    h = TRAILING_RETURN.sub("", h).rstrip()
    h = h[:len(h) - len(QUALIFIERS.search(h).group(0))].rstrip() if QUALIFIERS.search(h) else h
    if h.endswith("]"):
        return "lambda"
    if not h.endswith(")"):
        return None
    open_paren = matching_open(h, len(h) - 1)
    if open_paren <= 0:
        return None
    before = h[:open_paren].rstrip()
    if before.endswith("]"):
        return "lambda"
    m = re.search(r"(operator\s*\S+|~?[A-Za-z_]\w*)$", before)
    if not m:
        return None
    name = m.group(1)
    if name in CONTROL_KEYWORDS:
        return None
    return name


def functions_of(path):
    """(name, first line, last line) of every function and lambda body in the file."""
    with open(path, encoding="utf-8") as f:
        text = blank_comments_and_literals(f.read())
    line_of = []
    line = 1
    for c in text:
        line_of.append(line)
        if c == "\n":
            line += 1
    found = []
    stack = []  # (index of '{', name or None, index where the declaration starts)
    statement_start = 0
    for i, c in enumerate(text):
        if c == "{":
            head = text[statement_start:i]
            name = function_name(head)
            start = statement_start
            while start < i and text[start].isspace():
                start += 1
            # A lambda starts at its capture list, not at the statement holding it.
            if name == "lambda":
                capture = head.rfind("[")
                depth = 0
                for k in range(len(head) - 1, -1, -1):
                    if head[k] == "]":
                        depth += 1
                    elif head[k] == "[":
                        depth -= 1
                        if depth == 0 and re.match(r"\[[^\]]*\]\s*(\(|\{|mutable|->|$)",
                                                   head[k:]):
                            capture = k
                            break
                start = statement_start + capture
            stack.append((i, name, start))
            statement_start = i + 1
        elif c == "}":
            if stack:
                _, name, start = stack.pop()
                if name:
                    found.append((name, line_of[start], line_of[i]))
            statement_start = i + 1
        elif c == ";":
            statement_start = i + 1
        elif c == "#" and (i == 0 or text[i - 1] == "\n"):
            statement_start = text.find("\n", i) + 1 or len(text)
    return found


def read_allow_list(path):
    allowed = set()
    if not path:
        return allowed
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.split("#", 1)[0].strip()
            if line:
                allowed.add(line)
    return allowed


def main(argv):
    args = argv[1:]
    list_all = "--list" in args
    args = [a for a in args if a != "--list"]
    allow_path = None
    if "--allow" in args:
        k = args.index("--allow")
        allow_path = args[k + 1]
        del args[k:k + 2]
    if not args:
        print(__doc__, file=sys.stderr)
        return 2
    allowed = read_allow_list(allow_path)
    root = os.path.commonpath([os.path.abspath(a) for a in args])
    root = os.path.dirname(root) if os.path.isdir(root) else root
    over, used = [], set()
    for top in args:
        for folder, dirs, files in os.walk(top):
            dirs.sort()
            for name in sorted(files):
                if not name.endswith(SOURCE_SUFFIXES):
                    continue
                path = os.path.join(folder, name)
                rel = os.path.relpath(path, root)
                with open(path, encoding="utf-8") as f:
                    lines = f.read().count("\n")
                if lines > MAX_FILE_LINES:
                    entry = rel
                    (used.add(entry) if entry in allowed else over.append(
                        f"{rel}: {lines} lines (at most {MAX_FILE_LINES} per file)"))
                for fname, first, last in functions_of(path):
                    length = last - first + 1
                    if list_all:
                        print(f"{length:5d} {rel}:{first} {fname}")
                    if length > MAX_FUNCTION_LINES:
                        entry = f"{rel}:{fname}"
                        (used.add(entry) if entry in allowed else over.append(
                            f"{rel}:{first}: {fname}() is {length} lines "
                            f"(at most {MAX_FUNCTION_LINES})"))
    stale = sorted(allowed - used)
    for line in over:
        print(line)
    for entry in stale:
        print(f"note: {allow_path}: '{entry}' is within the limits now: remove it from the allow-list")
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
