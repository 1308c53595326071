// The pure modules (no DOM, no GPU), for the node tests.
export * from "./xxh3.js";
export * from "./format.js";
export * from "./select.js";
export * from "./camera.js";
