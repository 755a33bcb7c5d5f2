// Draws one frame of a greedy rollout on a canvas: the cart and its pole, the car on the hill with
// the flag, or the acrobot's two links under the bar. Physical constants follow the environments
// (CartPole track ±2.4 m, half-pole 0.5 m; MountainCar hill y = sin(3x)·0.45 + 0.55 over
// x ∈ [−1.2, 0.6], flag at 0.5; Acrobot links of 1 m from a fixed pivot, θ1 from straight down and
// θ2 relative to the first link, the bar 1 m above the pivot). Any other environment (a remote one)
// is drawn as one bar per observation feature, labelled with the names it declared. With no frame to
// draw, the canvas can say why instead.

/** The canvas's 2D context, sized to its box at the device's pixel ratio and cleared. */
function blank(canvas) {
  const ratio = window.devicePixelRatio || 1;
  const width = canvas.clientWidth || 640;
  const height = width / 2;
  canvas.width = width * ratio;
  canvas.height = height * ratio;
  const g = canvas.getContext("2d");
  g.setTransform(ratio, 0, 0, ratio, 0, 0);
  g.clearRect(0, 0, width, height);
  return { g, width, height };
}

/** `text` cut at spaces into lines no wider than `maxWidth` in the context's font. */
function wrap(g, text, maxWidth) {
  const lines = [];
  for (const word of text.split(" ").filter(Boolean)) {
    const last = lines.length ? `${lines[lines.length - 1]} ${word}` : word;
    if (lines.length && g.measureText(last).width <= maxWidth) lines[lines.length - 1] = last;
    else lines.push(word);
  }
  return lines;
}

/** Clears the canvas and writes `text` in its middle, wrapped to its width (nothing for ""). */
export function drawMessage(canvas, text) {
  const { g, width, height } = blank(canvas);
  const size = 15;
  g.font = `${size}px sans-serif`;
  g.fillStyle = "#5d6875";
  g.textAlign = "center";
  g.textBaseline = "middle";
  const lines = wrap(g, text, width - 32);
  lines.forEach((line, i) => g.fillText(line, width / 2, height / 2 + (i - (lines.length - 1) / 2) * size * 1.4));
}

export function drawFrame(canvas, env, state, names = []) {
  const { g, width, height } = blank(canvas);
  if (env.startsWith("CartPole") && state.length === 4) drawCartPole(g, width, height, state);
  else if (env.startsWith("MountainCar") && state.length === 2) drawMountainCar(g, width, height, state);
  else if (env.startsWith("Acrobot") && state.length === 4) drawAcrobot(g, width, height, state);
  else drawFeatures(g, width, height, state, names);
}

function drawFeatures(g, width, height, values, names) {
  const scale = Math.max(1e-9, ...values.map((v) => Math.abs(v)));
  const row = height / Math.max(1, values.length);
  const middle = width * 0.6;
  g.font = `${Math.min(14, row * 0.6)}px sans-serif`;
  g.textBaseline = "middle";
  values.forEach((v, i) => {
    const y = i * row + row / 2;
    g.fillStyle = "#1f2937";
    g.fillText(`${names[i] || `x${i}`} = ${v.toPrecision(4)}`, 8, y);
    g.fillStyle = v >= 0 ? "#2563eb" : "#dc2626";
    const length = (Math.abs(v) / scale) * (width - middle - 8) * 0.5;
    g.fillRect(v >= 0 ? middle + (width - middle) / 2 : middle + (width - middle) / 2 - length, y - row * 0.3, length, row * 0.6);
  });
}

function drawCartPole(g, width, height, [x, , theta]) {
  const scale = width / 4.8;
  const ground = height * 0.75;
  g.strokeStyle = "#5d6875";
  g.beginPath();
  g.moveTo(0, ground);
  g.lineTo(width, ground);
  g.stroke();
  const cx = width / 2 + x * scale;
  const cartW = 0.5 * scale;
  const cartH = 0.3 * scale;
  g.fillStyle = "#1d232b";
  g.fillRect(cx - cartW / 2, ground - cartH, cartW, cartH);
  const poleLength = 2 * 0.5 * scale;
  g.strokeStyle = "#c0362c";
  g.lineWidth = Math.max(4, scale * 0.1);
  g.beginPath();
  g.moveTo(cx, ground - cartH);
  g.lineTo(cx + Math.sin(theta) * poleLength, ground - cartH - Math.cos(theta) * poleLength);
  g.stroke();
  g.lineWidth = 1;
}

function drawMountainCar(g, width, height, [position]) {
  const toX = (p) => ((p + 1.2) / 1.8) * width;
  const toY = (p) => height - (Math.sin(3 * p) * 0.45 + 0.55) * height * 0.8 - height * 0.08;
  g.strokeStyle = "#5d6875";
  g.beginPath();
  for (let i = 0; i <= 100; i++) {
    const p = -1.2 + (1.8 * i) / 100;
    if (i === 0) g.moveTo(toX(p), toY(p));
    else g.lineTo(toX(p), toY(p));
  }
  g.stroke();
  const fx = toX(0.5);
  const fy = toY(0.5);
  g.strokeStyle = "#1d232b";
  g.beginPath();
  g.moveTo(fx, fy);
  g.lineTo(fx, fy - 30);
  g.stroke();
  g.fillStyle = "#9a6700";
  g.fillRect(fx, fy - 30, 18, 10);
  g.fillStyle = "#2463eb";
  g.beginPath();
  g.arc(toX(position), toY(position) - 8, 8, 0, 2 * Math.PI);
  g.fill();
}

function drawAcrobot(g, width, height, [theta1, theta2]) {
  const scale = height / 4.4;
  const pivot = { x: width / 2, y: height / 2 };
  // Screen y grows downwards; a link at angle 0 hangs straight down.
  const elbow = { x: pivot.x + Math.sin(theta1) * scale, y: pivot.y + Math.cos(theta1) * scale };
  const tip = {
    x: elbow.x + Math.sin(theta1 + theta2) * scale,
    y: elbow.y + Math.cos(theta1 + theta2) * scale,
  };
  g.strokeStyle = "#5d6875";
  g.setLineDash([6, 4]);
  g.beginPath();
  g.moveTo(width * 0.2, pivot.y - scale);
  g.lineTo(width * 0.8, pivot.y - scale);
  g.stroke();
  g.setLineDash([]);
  g.strokeStyle = "#2463eb";
  g.lineWidth = Math.max(4, scale * 0.08);
  g.beginPath();
  g.moveTo(pivot.x, pivot.y);
  g.lineTo(elbow.x, elbow.y);
  g.lineTo(tip.x, tip.y);
  g.stroke();
  g.lineWidth = 1;
  g.fillStyle = "#1d232b";
  for (const joint of [pivot, elbow]) {
    g.beginPath();
    g.arc(joint.x, joint.y, 5, 0, 2 * Math.PI);
    g.fill();
  }
}
