"""Generated blocks in hand-written docs: the text between <!-- NAME:begin --> and
<!-- NAME:end --> is replaced (or the block appended when the doc has none), the rest kept; the
file is rewritten atomically. Shared by the scripts that write tables into docs/."""
import os
import re


def replace_block(text, name, body):
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    block = f"{begin}\n{body}\n{end}"
    if begin in text and end in text:
        return re.sub(re.escape(begin) + r".*?" + re.escape(end), lambda _: block, text, flags=re.S)
    return text + ("\n" if text and not text.endswith("\n") else "") + "\n" + block + "\n"


def write_atomically(path, text):
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def update_doc_block(path, name, body):
    """Replaces block NAME of the doc at path with body."""
    with open(path) as f:
        text = f.read()
    write_atomically(path, replace_block(text, name, body))
