"""Similarity between a class's scripts for one assignment: winnowed fingerprints (Schleimer,
Wilkerson and Aiken 2003, the algorithm behind MOSS) over normalized Python tokens.

Pure: ``compare(scripts, starter)`` takes (submission id, student, text) triples and answers
every pair that shares code, with a score 0..1 and the matching line ranges. It reads no
database and no file; the API route (``server.api.routes.similarity``) feeds it.

Mechanism and invariants:

- **Tokens.** ``tokenize`` splits a script; comments and blank lines are dropped, every
  identifier that is not a keyword becomes ``N``, every number ``0``, every string ``S``. So
  renaming variables, rewording comments or changing constants does not hide a copy; keywords,
  operators, line ends and indentation (the code's shape) do count. Past the point where
  ``tokenize`` gives up on a broken script, a coarse word/symbol split with the same
  normalization takes over.
- **Fingerprints.** Every run of ``k`` consecutive tokens (a k-gram) is hashed (BLAKE2b, so
  results are the same in every process); winnowing keeps the minimum hash of each window of
  ``window`` consecutive k-gram hashes. Guarantee: a shared run of at least ``k + window - 1``
  tokens is always found; runs shorter than ``k`` tokens never count (noise such as a common
  ``for N in N ( N ) :``).
- **Boilerplate.** Every k-gram of the starter script is boilerplate: it is never a match and
  its tokens are left out of a script's size, so students who all keep the starter do not
  look alike and a script that is mostly starter is not diluted.
- **Score.** A script's *coverage* in a pair is the fraction of its own (non-boilerplate)
  tokens inside k-grams it shares with the other; the pair's ``score`` is the larger of the
  two coverages (a copied block inside a longer script still shows). A fingerprint more than
  ``max_holders`` scripts share is common code (``d.goto`` after ``d.goto``) and no match,
  as in MOSS; it stays in the scripts' sizes. Scores do not depend on
  the order of the input; each pair is reported once with ``a`` the smaller submission id.
"""

from __future__ import annotations

import hashlib
import io
import keyword
import re
import tokenize
from collections import defaultdict
from dataclasses import dataclass
from itertools import combinations

#: Default k-gram length (tokens): shared runs shorter than this never count.
NOISE_TOKENS = 25
#: Default winnowing window (k-grams): runs of NOISE_TOKENS + WINDOW - 1 tokens are always found.
WINDOW = 6
#: A fingerprint in more scripts than this is common code (an idiom of the course), not a
#: copy: MOSS's ``-m`` and its default.
MAX_HOLDERS = 10
#: At most this many positions of one hash per script take part in line matching (a hash
#: repeated more often is repetitive code; its coverage still counts in full).
MAX_POSITIONS = 8

_SKIP = frozenset({tokenize.COMMENT, tokenize.NL, tokenize.ENCODING, tokenize.ENDMARKER})
_FALLBACK = re.compile(r"[A-Za-z_]\w*|\d[\w.]*|'[^'\n]*'|\"[^\"\n]*\"|[^\s\w]")


@dataclass(frozen=True)
class Script:
    """One student's script: the submission it comes from, who wrote it, its text."""

    submission_id: int
    student: str
    text: str


@dataclass(frozen=True)
class Match:
    """A stretch of code two scripts share: 1-based inclusive line ranges in each."""

    a_lines: tuple[int, int]
    b_lines: tuple[int, int]


@dataclass(frozen=True)
class Pair:
    """Two scripts that share code. ``a`` has the smaller submission id; ``score`` is
    ``max(a_coverage, b_coverage)``, each 0..1."""

    a: Script
    b: Script
    score: float
    a_coverage: float
    b_coverage: float
    matches: tuple[Match, ...]


@dataclass(frozen=True)
class Token:
    kind: str
    line: int


@dataclass
class Fingerprint:
    """A script's tokens, its winnowed fingerprints (hash -> k-gram start positions,
    boilerplate removed) and its own (non-boilerplate) token count."""

    tokens: list[Token]
    selected: dict[int, list[int]]
    own_tokens: int


def tokens(text: str) -> list[Token]:
    """The script's normalized tokens with their 1-based line numbers. Where ``tokenize``
    gives up (an unterminated string, a bad dedent), the lines after the last token it gave
    are split coarsely instead, so the code before the error still compares exactly."""
    found: list[Token] = []
    try:
        for t in tokenize.generate_tokens(io.StringIO(text).readline):
            if t.type not in _SKIP:
                found.append(_normalize(t))
    except (tokenize.TokenError, SyntaxError):
        resume = found[-1].line + 1 if found else 1
        return found + _coarse(text, resume)
    return found


def _coarse(text: str, first_line: int) -> list[Token]:
    """Words, numbers, one-line strings and symbols of lines ``first_line`` on, normalized."""
    out = []
    for line, source in enumerate(text.splitlines()[first_line - 1:], start=first_line):
        out.extend(Token(_word(m.group()), line) for m in _FALLBACK.finditer(source))
    return out


def _normalize(t: tokenize.TokenInfo) -> Token:
    if t.type == tokenize.NAME:
        kind = t.string if keyword.iskeyword(t.string) else "N"
    elif t.type == tokenize.NUMBER:
        kind = "0"
    elif t.type == tokenize.STRING:
        kind = "S"
    else:
        kind = tokenize.tok_name[t.type] if t.type != tokenize.OP else t.string
    return Token(kind, t.start[0])


def _word(word: str) -> str:
    if word[0].isalpha() or word[0] == "_":
        return word if keyword.iskeyword(word) else "N"
    if word[0].isdigit():
        return "0"
    return "S" if word[0] in "'\"" else word


def kgram_hashes(toks: list[Token], k: int) -> list[int]:
    """The 64-bit hash of every k-gram (``len(toks) - k + 1`` of them, none if shorter)."""
    kinds = [t.kind for t in toks]
    return [int.from_bytes(hashlib.blake2b("\x1f".join(kinds[i:i + k]).encode(),
                                           digest_size=8).digest())
            for i in range(len(kinds) - k + 1)]


def winnow(hashes: list[int], window: int) -> list[int]:
    """Positions of the winnowed k-grams: the minimum of each window of ``window`` hashes
    (the rightmost on ties), each position once, ascending. Shorter inputs keep their minimum."""
    if not hashes:
        return []
    width = min(window, len(hashes))
    chosen: set[int] = set()
    for start in range(len(hashes) - width + 1):
        win = hashes[start:start + width]
        low = min(win)
        chosen.add(start + width - 1 - win[::-1].index(low))
    return sorted(chosen)


def fingerprint(text: str, boilerplate: frozenset[int], k: int, window: int) -> Fingerprint:
    """The script's fingerprint with every k-gram hash in ``boilerplate`` left out."""
    toks = tokens(text)
    hashes = kgram_hashes(toks, k)
    own = len(toks) - _span_tokens([i for i, h in enumerate(hashes) if h in boilerplate], k)
    selected: dict[int, list[int]] = defaultdict(list)
    for pos in winnow(hashes, window):
        if hashes[pos] not in boilerplate:
            selected[hashes[pos]].append(pos)
    return Fingerprint(toks, dict(selected), own)


def _span_tokens(starts: list[int], k: int) -> int:
    """How many token positions lie inside the k-grams starting at ``starts`` (the length
    of the union of ``[s, s + k)``)."""
    total, reach = 0, -1
    for s in sorted(starts):
        end = s + k
        if end > reach:
            total += end - max(s, reach)
            reach = end
    return total


def compare(scripts: list[Script], starter: str = "", *, threshold: float = 0.0,
            max_holders: int = MAX_HOLDERS, k: int = NOISE_TOKENS,
            window: int = WINDOW) -> list[Pair]:
    """The pairs of ``scripts`` that share code and score at least ``threshold``, best score
    first (ties by submission ids). ``starter``'s code is boilerplate; a fingerprint found in
    more than ``max_holders`` scripts is common code, not a copy. ``k`` >= 1 tokens,
    ``window`` >= 1 k-grams."""
    if k < 1 or window < 1:
        raise ValueError(f"k and window must be at least 1 (got k={k}, window={window})")
    boilerplate = frozenset(kgram_hashes(tokens(starter), k))
    ordered = sorted(scripts, key=lambda s: s.submission_id)
    prints = [fingerprint(s.text, boilerplate, k, window) for s in ordered]
    holders: dict[int, list[int]] = defaultdict(list)
    for i, fp in enumerate(prints):
        for h in fp.selected:
            holders[h].append(i)
    common = {h for h, docs in holders.items() if len(docs) > max_holders}
    candidates = {pair for h, docs in holders.items() if h not in common
                  for pair in combinations(docs, 2)}
    pairs = []
    for i, j in candidates:
        fa, fb = prints[i], prints[j]
        shared = (fa.selected.keys() & fb.selected.keys()) - common
        cov_a, cov_b = _coverage(fa, shared, k), _coverage(fb, shared, k)
        if max(cov_a, cov_b) >= threshold:
            pairs.append(Pair(ordered[i], ordered[j], max(cov_a, cov_b), cov_a, cov_b,
                              _matches(fa, fb, shared, k)))
    return sorted(pairs, key=lambda p: (-p.score, p.a.submission_id, p.b.submission_id))


def _coverage(fp: Fingerprint, shared: set[int], k: int) -> float:
    if fp.own_tokens <= 0:
        return 0.0
    inside = _span_tokens([p for h in shared for p in fp.selected[h]], k)
    return min(1.0, inside / fp.own_tokens)


def _matches(fa: Fingerprint, fb: Fingerprint, shared: set[int], k: int
             ) -> tuple[Match, ...]:
    """Shared k-grams chained along diagonals (same offset between the two scripts, each
    next one starting within the previous k-gram) into spans, as line ranges, in a's order."""
    by_offset: dict[int, list[int]] = defaultdict(list)
    for h in shared:
        for pa in fa.selected[h][:MAX_POSITIONS]:
            for pb in fb.selected[h][:MAX_POSITIONS]:
                by_offset[pa - pb].append(pa)
    spans: list[tuple[int, int, int]] = []  # (a start, a end exclusive, offset)
    for offset, starts in by_offset.items():
        starts.sort()
        lo, hi = starts[0], starts[0] + k
        for s in starts[1:]:
            if s > hi:
                spans.append((lo, hi, offset))
                lo = s
            hi = max(hi, s + k)
        spans.append((lo, hi, offset))
    spans.sort()
    matches = [Match((fa.tokens[lo].line, fa.tokens[hi - 1].line),
                     (fb.tokens[lo - off].line, fb.tokens[hi - 1 - off].line))
               for lo, hi, off in spans]
    return tuple(dict.fromkeys(matches))
