// ESLint flat config for the dashboard's JavaScript (run by tests/lint/eslint.sh, which puts ESLint's
// packages on NODE_PATH: they live in a cache folder outside the repo, so require() them from there).
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);
const js = require("@eslint/js");
const globals = require("globals");

export default [
  { ignores: ["static/vendor/**"] },
  js.configs.recommended,
  {
    files: ["static/js/**/*.js"],
    languageOptions: {
      ecmaVersion: "latest",
      sourceType: "module",
      globals: globals.browser,
    },
    rules: {
      "no-unused-vars": "error",
    },
  },
];
