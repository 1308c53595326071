// Shader sources bundled as text by esbuild (build.mjs `loader`).
declare module "*.wgsl" {
  const source: string;
  export default source;
}
declare module "*.glsl" {
  const source: string;
  export default source;
}
