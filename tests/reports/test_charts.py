import cv2

from reports.charts import pyplot, save_figure


def test_save_figure_writes_a_png_of_the_figure_size(tmp_path):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4, 2))
    ax.plot([0, 1], [1, 0])
    path = save_figure(fig, tmp_path / "sub" / "c.png", dpi=50)
    img = cv2.imread(str(path))
    assert img.shape[:2] == (100, 200)
    assert sorted(p.name for p in path.parent.iterdir()) == ["c.png"]
