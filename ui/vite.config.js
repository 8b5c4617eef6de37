// Built by scripts/bootstrap.sh into app/ui_dist, which the API serves at /ui (app/ui.py).
import { defineConfig } from "vite";

export default defineConfig({
  base: "/ui/",
  build: {
    outDir: "../app/ui_dist",
    emptyOutDir: true,
    chunkSizeWarningLimit: 1200, // three.js alone is ~700 kB; one bundle, served locally
  },
});
