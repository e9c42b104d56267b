<scene version="3.0.0">
    <!-- a shape id saved in Latin-1 (0xE9 for e acute): not UTF-8 -->
    <shape type="sphere" id="café"/>
</scene>
