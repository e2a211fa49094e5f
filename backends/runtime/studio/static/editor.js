// The .lab editor: a textarea over a backdrop that draws the diagnostics at their line and
// column (wavy underlines), a gutter with line numbers and markers, and the list below.
const esc = (s) => s.replace(/&/g, '&amp;').replace(/</g, '&lt;').replace(/>/g, '&gt;');

export class Editor {
  constructor({ source, backdrop, gutter, list, count, onChange }) {
    Object.assign(this, { source, backdrop, gutter, list, count, onChange });
    this.diagnostics = [];
    source.addEventListener('input', () => { this.layout(); onChange(this.text); });
    source.addEventListener('scroll', () => { backdrop.scrollTop = source.scrollTop; backdrop.scrollLeft = source.scrollLeft; });
    source.addEventListener('keydown', (e) => {
      if (e.key === 'Tab') { e.preventDefault(); document.execCommand('insertText', false, '  '); }
    });
  }
  get text() { return this.source.value; }
  set text(v) { this.source.value = v; this.layout(); }
  layout() {
    const rows = this.text.split('\n');
    this.source.style.height = `${Math.max(rows.length + 2, 20) * 18 + 8}px`;
    this.source.style.width = `${Math.max(...rows.map((r) => r.length), 40) + 4}ch`;
    this.redraw(rows);
  }
  /** Gutter and backdrop, one element per line: only the lines whose text or marks changed are
   * written (a keystroke or a new diagnostic repaints a line or two, not the whole editor). */
  redraw(rows = this.text.split('\n')) {
    const worst = new Map(), marks = new Map();
    for (const d of this.diagnostics) {
      if (!d.line) continue;
      if (worst.get(d.line) !== 'err') worst.set(d.line, d.severity === 'error' ? 'err' : 'warn');
      // lark's 1-based columns, (line, col) to (end_line, end_col), clipped to each line it covers
      const l0 = d.line, c0 = Math.max(d.col || 1, 1) - 1;
      let l1 = d.end_line || l0, c1 = d.end_line ? Math.max(d.end_col || (d.col || 1) + 1, 1) - 1 : c0 + 1;
      if (l1 < l0 || (l1 === l0 && c1 <= c0)) { l1 = l0; c1 = c0 + 1; }
      for (let l = l0; l <= l1 && l <= rows.length; l++) {
        const len = rows[l - 1].length;
        let a = l === l0 ? c0 : 0, b = l === l1 ? c1 : len;
        a = Math.min(a, len); b = Math.min(b, len);
        if (b <= a) { if (len === 0) continue; a = Math.max(Math.min(a, len - 1), 0); b = a + 1; }  // at a line's end: its last character
        if (!marks.has(l)) marks.set(l, []);
        marks.get(l).push([a, b, d.severity]);
      }
    }
    const gutter = rows.map((_, i) => [worst.get(i + 1) || '', String(i + 1)]);
    const back = rows.map((row, i) => {
      const ms = (marks.get(i + 1) || []).sort((x, y) => x[0] - y[0]);
      let html = '', pos = 0;
      for (const [a, b, sev] of ms) {
        if (a < pos) continue;
        html += esc(row.slice(pos, a)) + `<mark class="${sev}">${esc(row.slice(a, b))}</mark>`;
        pos = b;
      }
      return html + esc(row.slice(pos));
    });
    sync(this.gutter, gutter, (el, [cls, n], i) => { el.className = cls; el.dataset.line = String(i + 1); el.textContent = n; });
    sync(this.backdrop, back.map((h) => [h]), (el, [h]) => { el.innerHTML = h; });
  }
  show(diagnostics) {
    this.diagnostics = diagnostics;
    this.redraw();
    this.count.textContent = diagnostics.length ? `(${diagnostics.length})` : '';
    this.list.replaceChildren(...diagnostics.map((d) => item(d, () => this.select(d.line, d.col))));
  }
  select(line, col) {
    if (!line) return;
    const lines = this.text.split('\n');
    let off = 0;
    for (let i = 0; i < line - 1 && i < lines.length; i++) off += lines[i].length + 1;
    off += Math.max((col || 1) - 1, 0);
    this.source.focus();
    this.source.setSelectionRange(off, off + 1);
    const top = (line - 3) * 18;
    this.source.parentElement.parentElement.scrollTop = Math.max(top, 0);
  }
}

/** ``parent``'s line elements (a span and a newline each) made to show ``rows``: a line is
 * written only when its row differs from what it shows. */
function sync(parent, rows, write) {
  const els = parent._lines || (parent._lines = []);
  if (!parent._tail) { parent.textContent = ''; parent._tail = parent.appendChild(document.createTextNode('\n')); }
  for (let i = 0; i < rows.length; i++) {
    let el = els[i];
    if (!el) {
      el = document.createElement('span');
      el._row = null;
      parent.insertBefore(el, parent._tail);
      parent.insertBefore(document.createTextNode('\n'), parent._tail);
      els.push(el);
    }
    const key = rows[i].join('\u0000');
    if (el._row !== key) { write(el, rows[i], i); el._row = key; }
  }
  while (els.length > rows.length) {
    const el = els.pop();
    el.nextSibling.remove();
    el.remove();
  }
}

export function item(d, onClick) {
  const li = document.createElement('li');
  li.className = d.severity;
  li.dataset.line = d.line ?? '';
  li.dataset.code = d.code;
  li.textContent = `${d.line ? `${d.line}:${d.col} ` : ''}${d.code} ${d.message}${d.hint ? ` (${d.hint})` : ''}`;
  li.addEventListener('click', onClick);
  return li;
}
