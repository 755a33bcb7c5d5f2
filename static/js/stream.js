// The live event stream: one WebSocket to /v1/stream that reconnects by itself with backoff and hands
// every event to the listeners registered with onEvent.

import { token } from "./api.js";

const listeners = new Set();
const statusListeners = new Set();
let socket = null;
let retry = 500;
let timer = null; // a reconnect waiting for its backoff
let dropped = false; // the last socket was lost: events may have been missed until the next opens

export function onEvent(listener) {
  listeners.add(listener);
  return () => listeners.delete(listener);
}

export function onConnection(listener) {
  statusListeners.add(listener);
}

function announce(live) {
  statusListeners.forEach((l) => l(live));
}

/** Opens the stream, closing and forgetting any socket before it (and any reconnect pending). */
export function connect() {
  clearTimeout(timer);
  timer = null;
  forget(socket);
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const query = token() ? `?token=${encodeURIComponent(token())}` : "";
  const ws = new WebSocket(`${scheme}://${location.host}/v1/stream${query}`);
  socket = ws;
  ws.onopen = () => {
    retry = 500;
    announce(true);
    if (dropped) {
      // Events sent while no socket was open are gone: tell listeners as the server tells a
      // subscriber that fell behind, so they fetch afresh.
      dropped = false;
      const lost = { type: "lagged", skipped: null };
      listeners.forEach((l) => l(lost));
    }
  };
  ws.onmessage = (message) => {
    const event = JSON.parse(message.data);
    listeners.forEach((l) => l(event));
  };
  ws.onclose = () => {
    if (socket !== ws) return; // closed on purpose: replaced by a newer socket
    socket = null;
    dropped = true;
    announce(false);
    timer = setTimeout(connect, retry);
    retry = Math.min(retry * 2, 10000);
  };
}

/** Closes a socket on purpose: none of its handlers runs again, so it neither reports nor reconnects. */
function forget(ws) {
  if (!ws) return;
  ws.onopen = ws.onmessage = ws.onclose = null;
  // Closing a socket still connecting makes the browser log an error; close it once it opens instead.
  if (ws.readyState === WebSocket.CONNECTING) ws.onopen = () => ws.close();
  else ws.close();
}

/**
 * Resolves once the socket is open (so listeners hear events from then on), or has closed, or after
 * 3 s: a stream that cannot connect holds nothing up.
 */
export function opened() {
  const ws = socket;
  if (!ws || ws.readyState !== WebSocket.CONNECTING) return Promise.resolve();
  return new Promise((resolve) => {
    ws.addEventListener("open", resolve, { once: true });
    ws.addEventListener("close", resolve, { once: true });
    setTimeout(resolve, 3000);
  });
}

/** Reconnects now (e.g. after the token changed). */
export function reconnect() {
  retry = 500;
  connect();
}
