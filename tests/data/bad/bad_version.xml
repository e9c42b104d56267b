<scene version="3.0">
    <shape type="rectangle"/>
</scene>
