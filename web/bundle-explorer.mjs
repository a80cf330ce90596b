// How templates/explorer/static/explorer.js is made: the explorer's modules (templates/explorer/src/,
// main.js the entry) bundled by esbuild into one classic script, since browsers refuse ES-module
// imports from file://. `make explorer-bundle` runs this; `make generate` only copies the result.
// `node bundle-explorer.mjs OUT` writes the bundle to OUT instead (the test that the committed one
// is up to date compares the two).
import { build } from "esbuild";
import { fileURLToPath } from "node:url";

const here = fileURLToPath(new URL(".", import.meta.url));
await build({
    absWorkingDir: here,
    entryPoints: ["../templates/explorer/src/main.js"],
    outfile: process.argv[2] || "../templates/explorer/static/explorer.js",
    bundle: true,
    format: "iife",
    target: "es2020",
    charset: "utf8",
    banner: { js: "// Made by web/bundle-explorer.mjs (`make explorer-bundle`) from templates/explorer/src/: edit those, not this." },
    logLevel: "warning",
});
