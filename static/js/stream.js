// The live event stream: one WebSocket to /v1/stream that reconnects by itself with backoff and hands
// every event to the listeners registered with onEvent.

import { token } from "./api.js";

const listeners = new Set();
const statusListeners = new Set();
let socket = null;
let retry = 500;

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

export function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const query = token() ? `?token=${encodeURIComponent(token())}` : "";
  socket = new WebSocket(`${scheme}://${location.host}/v1/stream${query}`);
  socket.onopen = () => {
    retry = 500;
    announce(true);
  };
  socket.onmessage = (message) => {
    const event = JSON.parse(message.data);
    listeners.forEach((l) => l(event));
  };
  socket.onclose = () => {
    announce(false);
    setTimeout(connect, retry);
    retry = Math.min(retry * 2, 10000);
  };
}

/** Reconnects now (e.g. after the token changed). */
export function reconnect() {
  if (socket) {
    socket.onclose = null;
    socket.close();
  }
  connect();
}
