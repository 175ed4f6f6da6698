"""Counts in words for the messages people read: ``counted(1, "line")`` is "1 line", ``counted(3, "line")``
"3 lines"."""


def counted(n: int, word: str, plural: str | None = None) -> str:
    """``n`` and ``word``, in the plural (``plural``, else ``word`` + "es" after s/sh/ch/x, else + "s")
    unless n is 1."""
    if n == 1:
        return f"1 {word}"
    if plural is None:
        plural = word + ("es" if word.endswith(("s", "sh", "ch", "x")) else "s")
    return f"{n} {plural}"
