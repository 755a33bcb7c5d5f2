// Small DOM helpers shared by the dashboard's views: element building, a toast for errors, and
// number formatting.

export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") node.className = v;
    else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
    else if (v === true) node.setAttribute(k, "");
    else if (v !== false && v != null) node.setAttribute(k, v);
  }
  for (const c of children.flat()) node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return node;
}

export function toast(message) {
  const t = document.getElementById("toast");
  t.textContent = message;
  t.hidden = false;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => (t.hidden = true), 6000);
}

/** Runs `work`, toasting what it throws; a refused token (401) is not toasted: the token banner says it. */
export async function attempt(work) {
  try {
    return await work();
  } catch (e) {
    if (e.status !== 401) toast(e.message || String(e));
    return undefined;
  }
}

export const fmt = (x, digits = 1) => (x == null || Number.isNaN(x) ? "–" : Number(x).toFixed(digits));

/** An agent's label: its name, else its id. */
export const label = (a) => a.name || a.id;

