// Sort a table.sortable by the column whose header is clicked; a second click reverses.
// Cells carry their sort key in data-sort; numeric columns sort as numbers, empty cells last.
"use strict";
(function () {
  function key(row, index) {
    const cell = row.cells[index];
    return cell ? cell.getAttribute("data-sort") || cell.textContent.trim() : "";
  }
  function sortBy(table, index, header) {
    const body = table.tBodies[0];
    const rows = Array.from(body.rows);
    const descending = header.getAttribute("aria-sort") === "ascending";
    const numeric = rows.every(function (r) { const k = key(r, index); return k === "" || !isNaN(Number(k)); });
    rows.sort(function (a, b) {
      const ka = key(a, index), kb = key(b, index);
      if (ka === "" || kb === "") return (ka === "") - (kb === "");
      const order = numeric ? Number(ka) - Number(kb) : ka.localeCompare(kb, undefined, { numeric: true });
      return descending ? -order : order;
    });
    rows.forEach(function (r) { body.appendChild(r); });
    Array.from(header.parentNode.cells).forEach(function (h) { h.removeAttribute("aria-sort"); });
    header.setAttribute("aria-sort", descending ? "descending" : "ascending");
  }
  document.querySelectorAll("table.sortable").forEach(function (table) {
    Array.from(table.tHead.rows[0].cells).forEach(function (header, index) {
      header.addEventListener("click", function () { sortBy(table, index, header); });
    });
  });
})();
