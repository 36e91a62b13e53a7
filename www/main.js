// The page: the playground mounted full-size, with every setting kept in the URL hash.
import { mountPlayground } from "./playground.js";

mountPlayground(document.getElementById("playground"), { hash: true });
