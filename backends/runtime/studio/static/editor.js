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
    const n = this.text.split('\n').length;
    const rows = this.text.split('\n');
    this.source.style.height = `${Math.max(n + 2, 20) * 18 + 8}px`;
    this.source.style.width = `${Math.max(...rows.map((r) => r.length), 40) + 4}ch`;
    this.drawGutter();
    this.drawBackdrop();
  }
  drawGutter() {
    const n = this.text.split('\n').length;
    const worst = new Map();
    for (const d of this.diagnostics) {
      if (!d.line) continue;
      const cls = d.severity === 'error' ? 'err' : 'warn';
      if (worst.get(d.line) !== 'err') worst.set(d.line, cls);
    }
    const out = [];
    for (let i = 1; i <= n; i++) {
      const c = worst.get(i);
      out.push(c ? `<span class="${c}" data-line="${i}">${i}</span>` : `${i}`);
    }
    this.gutter.innerHTML = out.join('\n');
  }
  drawBackdrop() {
    // Marks from (line, col) to (end_line, end_col), lark's 1-based columns.
    const lines = this.text.split('\n');
    const starts = [0];
    for (const l of lines) starts.push(starts[starts.length - 1] + l.length + 1);
    const at = (line, col) => Math.min(starts[Math.max(line, 1) - 1] + Math.max(col, 1) - 1, this.text.length);
    const ranges = this.diagnostics.filter((d) => d.line).map((d) => {
      const a = at(d.line, d.col || 1);
      let b = d.end_line ? at(d.end_line, d.end_col || (d.col || 1) + 1) : a + 1;
      if (b <= a) b = Math.min(a + 1, this.text.length);
      if (b === a) return null;  // at the very end: mark the last character instead
      return [a, b, d.severity];
    }).filter(Boolean).sort((x, y) => x[0] - y[0]);
    let html = '', pos = 0;
    for (const [a, b, sev] of ranges) {
      if (a < pos) continue;
      html += esc(this.text.slice(pos, a)) + `<mark class="${sev}">${esc(this.text.slice(a, b))}</mark>`;
      pos = b;
    }
    this.backdrop.innerHTML = html + esc(this.text.slice(pos)) + '\n';
  }
  show(diagnostics) {
    this.diagnostics = diagnostics;
    this.drawGutter();
    this.drawBackdrop();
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

export function item(d, onClick) {
  const li = document.createElement('li');
  li.className = d.severity;
  li.dataset.line = d.line ?? '';
  li.dataset.code = d.code;
  li.textContent = `${d.line ? `${d.line}:${d.col} ` : ''}${d.code} ${d.message}${d.hint ? ` (${d.hint})` : ''}`;
  li.addEventListener('click', onClick);
  return li;
}
