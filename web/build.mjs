// Bundles the dashboard into dist/ (index.html, app.js, app.css, job-document.md): esbuild, one file each, minified.
// CMake embeds dist/ into the cdpr-tune binary (scripts/embed_web.cmake), which serves it at /.
import { build } from "esbuild";
import { copyFileSync, mkdirSync, readFileSync, writeFileSync } from "node:fs";

mkdirSync("dist", { recursive: true });
await build({
  entryPoints: ["src/main.js"],
  bundle: true,
  minify: true,
  format: "iife",
  target: ["chrome110", "firefox110", "safari16"],
  outfile: "dist/app.js",
  legalComments: "none",
});
// uPlot's stylesheet, then ours.
const css = readFileSync("node_modules/uplot/dist/uPlot.min.css", "utf8") + "\n" + readFileSync("src/style.css", "utf8");
writeFileSync("dist/app.css", css);
copyFileSync("src/index.html", "dist/index.html");
copyFileSync("src/docs/job-document.md", "dist/job-document.md");  // the job-document reference (#/reference)
